//! # balbot-odrive: two ODrive axes over CAN as a balbot plant
//!
//! The pieces, one per file: the plant backend ([`backend`]); the
//! adapter's configuration ([`config`]); a classic CAN frame ([`frame`]); its time on
//! the bus, stuff bits counted exactly ([`bus_timing`]); ODrive's CANSimple
//! frames for firmware 0.5.x and 0.6.x ([`cansimple`]); the Lawicel/slcan
//! ASCII protocol of USB–CAN dongles ([`slcan`]); and the bus behind one
//! trait, SocketCAN or slcan over a serial device ([`transport`]); the IMU
//! through Linux IIO ([`iio`]), and the IIO tree a test or the simulator
//! serves ([`iio_fake`]); one ODrive axis as the simulator plays it
//! ([`sim_axis`]) and the bus with its timing ([`sim_bus`]).

pub mod backend;
pub mod bus_timing;
pub mod cansimple;
pub mod config;
pub mod fault;
pub mod frame;
pub mod iio;
pub mod iio_buffer;
pub mod iio_fake;
pub mod os_error;
pub mod sim_axis;
pub mod sim_bus;
pub mod slcan;
pub mod snippet;
pub mod transport;
