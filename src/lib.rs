//! `balbot`, the robot-side launcher, as a library: what `balbot run`
//! starts and watches, `balbot stop` and `balbot scenarios --show`. The
//! tools (sim, evaluate, check-plant, plot, monitor, record, replay, drive,
//! bridge, the benchmarks) are crates of their own.

pub mod launch;
pub mod merge;
pub mod observer;
pub mod recorder;
pub mod report;
pub mod show;
pub mod status;
pub mod stop;
pub mod supervisor;
