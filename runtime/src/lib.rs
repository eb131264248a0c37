//! What balbot's real-time processes need alike, on and around the tick:
//! real-time set-up of the loop thread, how a loop waits (event or spin),
//! latency histograms, the lock-free record rings and their writer threads,
//! CPU accounting, the counters' definition, command-line range checks, a
//! process's parent (for pairing with a sibling), and the marker that tells
//! iceoryx2's own allocations from balbot's.

pub mod alloc_audit;
pub mod arg;
pub mod cpu;
pub mod latency;
pub mod peer;
pub mod process_tree;
pub mod realtime;
#[macro_use]
pub mod say;
pub mod sink;
pub mod stats;
pub mod wait_mode;

pub use wait_mode::WaitMode;
