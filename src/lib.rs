//! balbot's command line as a library, so integration tests can drive the
//! offline simulator directly and the binaries as processes.

pub mod bridge;
pub mod check_plant;
pub mod drive;
pub mod evaluate;
pub mod hil;
pub mod launch;
pub mod merge;
pub mod monitor;
pub mod observer;
pub mod offline;
pub mod plot;
pub mod record;
pub mod replay;
pub mod report;
pub mod retime;
pub mod show;
pub mod source;
pub mod status;
pub mod stop;
pub mod supervisor;
