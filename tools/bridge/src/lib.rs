//! balbot beyond one machine: a robot's telemetry out and commands in over
//! Zenoh. A process apart from the loop ([`bridge`]), and the remote side
//! of balbot's tools ([`remote`]): `balbot monitor`, `drive`, `record` and
//! `stop` with `--zenoh`. The real-time binaries never link this crate.
//!
//! On the network, each message is its `#[repr(C)]` bytes tagged with its
//! type ([`codec`]), under `balbot/<instance>/…` ([`keys`]); who may
//! command is Zenoh's own authentication and access control ([`link`]), and
//! what may be commanded is screened before it is forwarded ([`screen`]).

pub mod bench;
pub mod bridge;
pub mod cli;
pub mod codec;
pub mod decimate;
pub mod keys;
pub mod link;
pub mod message;
pub mod remote;
pub mod ros2;
pub mod screen;
pub mod source;
