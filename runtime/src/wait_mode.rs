//! How a loop waits for its peer's sample: block on the wake-up event, or
//! busy-poll. A process option, not part of the wire contract.

/// How a process waits for its peer's sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum WaitMode {
    /// Block on the peer's wake-up event (iceoryx2 event service): no CPU
    /// while waiting, one kernel wake-up of latency.
    #[default]
    Event,
    /// Busy-poll the subscriber: lowest latency, one core per waiting
    /// process (pin it).
    Spin,
}

impl WaitMode {
    pub fn name(self) -> &'static str {
        match self {
            WaitMode::Event => "event",
            WaitMode::Spin => "spin",
        }
    }
}

impl std::str::FromStr for WaitMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "event" => Ok(WaitMode::Event),
            "spin" => Ok(WaitMode::Spin),
            other => Err(format!("unknown wait mode `{other}` (event, spin)")),
        }
    }
}
