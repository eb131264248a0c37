//! A run's timeline: every input the plant's driver handed its tick core,
//! with the time it handed it — the clock start, each wake-up, each torque
//! sample taken (its seq and time stamps), each publish, each decision, a
//! re-arm, the end. The core is a pure function of these, so the timeline
//! re-runs a real-time run exactly (`balbot sim --timeline`): misses, skips
//! and safe mode included. The process pushes cues to a record ring; how
//! they are stored is the recorder's (balbot-files writes
//! `plant-timeline.csv`).

use balbot_core::plant::tick::TickConfig;
use serde::{Deserialize, Serialize};

/// One input to the tick core.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cue {
    #[default]
    Nothing,
    Start {
        now_ns: u64,
    },
    TickDue {
        now_ns: u64,
        stop: bool,
    },
    /// A torque sample taken: what the core judges of it.
    Torque {
        now_ns: u64,
        seq: u64,
        publish_time_ns: u64,
        receive_time_ns: u64,
        flags: u32,
    },
    Published {
        now_ns: u64,
    },
    /// A torque sample from a publisher the plant is not paired with.
    Intruder {
        pid: i32,
    },
    Decide {
        now_ns: u64,
    },
    Rearm,
    Finish {
        now_ns: u64,
    },
    /// The run ended and every cue before it was written.
    End,
}

/// What a timeline says about the run it came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// The scenario's name and control period [ns].
    pub scenario: String,
    pub period_ns: u64,
    pub tick: TickConfig,
}
