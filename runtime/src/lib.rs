//! What balbot's real-time processes need alike, on and around the tick:
//! real-time set-up of the loop thread, how a loop waits (event or spin),
//! latency histograms, the lock-free record rings and their writer threads,
//! CPU accounting, the counters' definition, command-line range checks, and
//! the marker that tells iceoryx2's own allocations from balbot's.

pub mod alloc_audit;
pub mod arg;
pub mod counters;
pub mod cpu;
pub mod latency;
pub mod outbox;
pub mod realtime;
pub mod record;
pub mod stats;
pub mod wait_mode;

pub use wait_mode::WaitMode;
