//! # balbot-odrive-sim: the robot `balbot-odrive` drives, simulated
//!
//! balbot's robot physics ([`balbot_simulator::simulator`]) behind two
//! simulated ODrive axes on a CAN bus with its timing ([`rig`]), reached
//! the way a real USB–CAN dongle is — slcan over a serial line, here one
//! end of a pseudo-terminal ([`serve`]) — and the IMU as a fake IIO tree
//! the adapter reads as it would a kernel driver's ([`iio`]). The drives
//! are one ODrive axis each as its firmware behaves on the bus ([`axis`])
//! and the bus with its timing ([`bus`]), pure state machines with time an
//! argument; the adapter's own tests play against them too
//! (`tests/backend_on_sim_axes.rs`, `tests/iio_on_a_fake_tree.rs`).

pub mod axis;
pub mod bus;
pub mod iio;
pub mod rig;
pub mod serve;
pub mod summary;
