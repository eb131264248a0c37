//! # balbot-odrive: two ODrive axes over CAN as a balbot plant
//!
//! The pieces, one per file: a classic CAN frame ([`frame`]); its time on
//! the bus, stuff bits counted exactly ([`bus_timing`]); ODrive's CANSimple
//! frames for firmware 0.5.x and 0.6.x ([`cansimple`]); the Lawicel/slcan
//! ASCII protocol of USB–CAN dongles ([`slcan`]); and the bus behind one
//! trait, SocketCAN or slcan over a serial device ([`transport`]).

pub mod bus_timing;
pub mod cansimple;
pub mod frame;
pub mod slcan;
pub mod transport;
