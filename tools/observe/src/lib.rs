//! The operator's tools for a running robot, each a binary of its own that
//! `balbot` runs (`balbot monitor` runs `balbot-monitor`): so the launcher
//! that runs on the robot links none of their stacks (terminal UI,
//! Foxglove, MCAP, Zenoh).

pub mod drive;
pub mod monitor;
pub mod record;
pub mod replay;
