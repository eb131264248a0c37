//! What the plant counts over a run, defined once: the tick core
//! ([`crate::plant::tick::PlantTick`]) counts, the stats file stores, the launcher
//! merges sessions and the reports print from this one list.

crate::counters! {
    /// Counters of one plant session.
    pub struct PlantCounters {
        /// States published (ticks + 1 for a full run, less skipped ticks).
        sum states_published: u64,
        /// Answers received before their deadline.
        sum answered_in_time: u64,
        /// Ticks whose answer was not there by the deadline (torque held).
        sum deadline_misses: u64,
        /// First tick that missed, if any.
        first first_miss_tick: Option<u64>,
        /// Wake-ups one or more whole periods late ...
        sum overruns: u64,
        /// ... and the ticks they skipped.
        sum skipped_ticks: u64,
        /// Answers that arrived after their deadline (ignored).
        sum late_answers: u64,
        /// Answers for a seq never published (ignored).
        sum foreign_answers: u64,
        /// Torque samples from a publisher the plant is not paired with:
        /// never applied, never an answer (docs/security.md).
        sum intruder_torques: u64,
        /// A second answer to a seq already answered (ignored).
        sum duplicate_answers: u64,
        /// Commands refused: a non-finite torque (torque held).
        sum rejected_commands: u64,
        /// Commands refused: a publish time stamp from the future (torque held).
        sum future_commands: u64,
        /// Commands beyond the drive's peak torque, clamped to it.
        sum clamped_commands: u64,
        /// Watchdog: times safe mode was entered ...
        sum safe_mode_entries: u64,
        /// ... and left ...
        sum safe_mode_exits: u64,
        /// ... and the ticks spent in it.
        sum safe_mode_ticks: u64,
        /// The first tick in safe mode.
        first first_safe_tick: Option<u64>,
        /// The last tick safe mode ended at.
        last last_resume_tick: Option<u64>,
        /// Longest run of consecutive ticks without a valid command.
        max longest_invalid_streak: u64,
        /// Commands the controller flagged (singular, input rejected).
        sum flagged_commands: u64,
        /// Ticks a drive limit changed the command.
        sum saturated_ticks: u64,
        /// Ticks with |α| beyond the fall limit.
        sum fallen_ticks: u64,
        /// Ticks for which no answer arrived at all, in time or late.
        sum seq_gaps: u64,
        /// Tick records the ring had no room for: rows missing from trajectory.csv.
        sum dropped_records: u64,
        /// Events the ring had no room for: lines missing from plant-events.csv.
        sum dropped_events: u64,
        /// The run ended on a stop request (the tick then was the last).
        any stopped_by_signal: bool,
    }
}
