//! # balbot-odrive: two ODrive axes over CAN as a balbot plant
//!
//! The pieces, one per file: the plant backend ([`backend`]); the
//! adapter's configuration ([`config`]); a classic CAN frame ([`frame`]); its time on
//! the bus, stuff bits counted exactly ([`bus_timing`]); ODrive's CANSimple
//! frames for firmware 0.5.x and 0.6.x ([`cansimple`]); the Lawicel/slcan
//! ASCII protocol of USB–CAN dongles ([`slcan`]); and the bus behind one
//! trait, SocketCAN or slcan over a serial device ([`transport`]); the IMU
//! through Linux IIO ([`iio`], [`iio_buffer`]). The simulated axes, bus
//! and IIO tree it is tested against are `balbot-odrive-sim`'s.

pub mod backend;
pub mod bus_timing;
pub mod cansimple;
pub mod config;
pub mod fault;
pub mod frame;
pub mod iio;
pub mod iio_buffer;
pub mod os_error;
pub mod slcan;
pub mod snippet;
pub mod transport;
