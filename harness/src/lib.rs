//! What runs and watches balbot's processes from outside them — the
//! launcher (`balbot run`), the checker, the benchmarks and the tests: child
//! processes (signal, stop as a service manager does, find by instance),
//! the sibling binaries, the simulated hardware a run puts in the loop
//! (`--hil`), and a probe of a robot's state stream. Nothing
//! here runs on a real-time path.

pub mod binaries;
pub mod child;
pub mod exit;
pub mod hil;
pub mod output;
pub mod probe;
pub mod zenoh_args;
