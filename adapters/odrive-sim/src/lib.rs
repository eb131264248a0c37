//! # balbot-odrive-sim: the robot `balbot-odrive` drives, simulated
//!
//! balbot's robot physics ([`balbot_simulator::simulator`]) behind two
//! simulated ODrive axes on a CAN bus with its timing ([`rig`]), reached
//! the way a real USB–CAN dongle is — slcan over a serial line, here one
//! end of a pseudo-terminal ([`serve`]) — and the IMU as a fake IIO tree
//! the adapter reads as it would a kernel driver's.

pub mod rig;
pub mod serve;
pub mod summary;
