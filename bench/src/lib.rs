//! balbot's benchmark harness: the matrix of `balbot bench`, the floors each
//! figure is read against (transport, OS timer, compute), the Unix-socket
//! peer loop, and the report. The criterion benchmarks of the compute floor
//! are in `benches/step.rs`.

pub mod bus;
pub mod compute_floor;
pub mod deadline_floor;
pub mod faults;
pub mod flood;
pub mod machine;
pub mod mechanism;
pub mod observers;
pub mod peer;
pub mod pingpong;
pub mod report;
pub mod soak;
pub mod suite;
pub mod timer_floor;
pub mod uds_loop;
