//! balbot's rules, with no IO and no clock — quinn-proto beside quinn: a
//! state machine that is given the time and the samples, and says what to
//! send and what happened. The drivers around it (the real-time processes,
//! lockstep, a recorded timeline's replay) do the IO; the same core runs
//! in each, which is why a timeline re-runs a real-time run exactly.
//!
//! - [`pairing`]: whom each process obeys — the rule both drivers ask.
//! - [`plant`]: the plant's tick core — pairing, deadlines, overruns, the
//!   watchdog and resume, the per-command rules, its counters — and what a
//!   tick leaves behind (records, the control trace).
//! - [`control`]: the controller's tick core — screening, sessions,
//!   outages, command intake, intruders' states, its counters — and what it runs: the
//!   Mazur–Kędzierski law, the LQR baseline, the sampled controller, the
//!   outer loops.
//!
//! No iceoryx2, libc, clap, anyhow, signal-hook or clock in this crate's
//! tree or sources: `tests/dependencies.rs` and `tests/core_purity.rs`
//! fail if one creeps in.

pub mod control;
pub mod counters;
pub mod outbox;
pub mod pairing;
pub mod plant;
