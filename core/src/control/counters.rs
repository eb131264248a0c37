//! What the controller counts over a run, defined once: the tick core
//! ([`crate::control::tick::ControllerTick`]) counts, the stats file stores, the
//! launcher merges sessions and the reports print from this one list.

crate::counters! {
    /// Counters of one controller session.
    pub struct ControllerCounters {
        sum states_received: u64,
        sum torques_published: u64,
        /// States never seen: jumps in the received seq the plant did not flag SKIPPED.
        sum seq_gaps: u64,
        /// Ticks the plant skipped (overruns it flagged): no state to answer.
        sum skipped_ticks: u64,
        /// States with a seq not above the last one (repeated or backwards).
        sum stale_states: u64,
        /// States with a non-finite value (answered with zero torque, flagged).
        sum rejected_states: u64,
        /// States with a publish time stamp from the future (zero torque, flagged).
        sum future_states: u64,
        /// States claiming a control period outside 1 µs..1 s (zero torque, flagged).
        sum bad_period_states: u64,
        /// States of a robot that is down (zero torque, flagged STOOD_DOWN).
        sum fallen_states: u64,
        /// States flagged SAFE_MODE by the plant (η_r re-initialised on each).
        sum safe_mode_states: u64,
        /// Law results flagged singular or overflowed (zero torque).
        sum law_flags: u64,
        /// Times η_r was (re-)initialised from a state.
        sum reinitialisations: u64,
        /// A new plant (another publisher) took over the state service.
        sum new_sessions: u64,
        /// Motion commands taken ...
        sum commands_taken: u64,
        /// ... rejected (the previous goal kept) ...
        sum commands_rejected: u64,
        /// ... and the deadman's stops (a commander gone silent).
        sum deadman_stops: u64,
        /// Operator stops taken (`balbot stop`, the stop service, SIGUSR2).
        sum operator_stops: u64,
        /// Stretches of more than `state_timeout_periods` without a state.
        sum outages: u64,
        /// Longest gap between two states across an outage [ns].
        max longest_outage_ns: u64,
        /// Messages the event ring had no room for.
        sum dropped_records: u64,
        any final_seen: bool,
        any stopped_by_signal: bool,
    }
}
