//! What the monitor knows of a robot: the newest samples of every
//! service, and the last seconds of α and τ for the sparklines.

use anyhow::{bail, Result};
use balbot_bridge::source::{Received, Source, ZenohArgs};
use balbot_wire::{stats_role, MotionCommand, StateSample, StatsSample, TorqueCommand};
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// A robot that publishes nothing for this long is not running.
pub const ATTACH_TIMEOUT: Duration = Duration::from_millis(1200);
/// The sparklines' history, sampled every `HISTORY_STEP_NS` of plant time.
pub const HISTORY_LEN: usize = 250;
pub const HISTORY_STEP_NS: u64 = 20_000_000;

pub struct Watch {
    pub instance: String,
    source: Source,
    pub state: Option<StateSample>,
    pub torque: Option<TorqueCommand>,
    pub command: Option<MotionCommand>,
    pub plant_stats: Option<StatsSample>,
    pub controller_stats: Option<StatsSample>,
    /// State and torque flags seen since attaching (a DEADLINE_MISSED
    /// between two redraws is not lost).
    pub flags_seen: u32,
    pub torque_flags_seen: u32,
    pub alpha_history: VecDeque<f64>,
    pub tau_history: VecDeque<f64>,
    next_history_ns: u64,
    /// The drive's limits, when the monitor was told the scenario.
    pub limits: Option<balbot_model::DriveLimits>,
}

impl Watch {
    /// Robot `instance`, here or (with `--zenoh`) through its bridge.
    pub fn attach(instance: &str, zenoh: &ZenohArgs) -> Result<Self> {
        Ok(Self {
            instance: instance.to_string(),
            source: Source::attach("monitor", instance, zenoh)?,
            state: None,
            torque: None,
            command: None,
            plant_stats: None,
            controller_stats: None,
            flags_seen: 0,
            torque_flags_seen: 0,
            alpha_history: VecDeque::with_capacity(HISTORY_LEN),
            tau_history: VecDeque::with_capacity(HISTORY_LEN),
            next_history_ns: 0,
            limits: None,
        })
    }

    /// Wait until the robot's plant publishes; a clear error if it does not.
    pub fn wait_for_robot(&mut self) -> Result<()> {
        let start = Instant::now();
        while self.state.is_none() {
            self.poll()?;
            if start.elapsed() > ATTACH_TIMEOUT {
                bail!(
                    "robot `{}` is not running: no state from {} within {:.1} s",
                    self.instance,
                    self.source.origin(&self.instance),
                    ATTACH_TIMEOUT.as_secs_f64()
                );
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        Ok(())
    }

    /// Take everything waiting.
    pub fn poll(&mut self) -> Result<()> {
        self.poll_each(|_| {}, |_| {}, |_| {}, |_| {})
    }

    /// Take everything waiting, handing each sample on as it comes (a
    /// bridge to another transport sees every one, not only the newest).
    pub fn poll_each(
        &mut self,
        mut on_state: impl FnMut(&StateSample),
        mut on_torque: impl FnMut(&TorqueCommand),
        mut on_command: impl FnMut(&MotionCommand),
        mut on_stats: impl FnMut(&StatsSample),
    ) -> Result<()> {
        let Self {
            source,
            state,
            torque,
            command,
            plant_stats,
            controller_stats,
            flags_seen: flags,
            torque_flags_seen: torque_flags,
            alpha_history: alphas,
            tau_history: taus,
            next_history_ns: next,
            ..
        } = self;
        source.drain(|r| match r {
            Received::State(s) => {
                on_state(&s);
                *flags |= s.flags;
                if s.plant_time_ns >= *next {
                    push(alphas, s.q[5]);
                    push(taus, (s.delivered_tau_nm[0] + s.delivered_tau_nm[1]) / 2.0);
                    *next = s.plant_time_ns + HISTORY_STEP_NS;
                }
                *state = Some(s);
            }
            Received::Torque(t) => {
                on_torque(&t);
                *torque_flags |= t.flags;
                *torque = Some(t);
            }
            Received::Command(c) => {
                on_command(&c);
                *command = Some(c);
            }
            Received::Stats(s) => {
                on_stats(&s);
                match s.role {
                    stats_role::CONTROLLER => *controller_stats = Some(s),
                    _ => *plant_stats = Some(s),
                }
            }
        })
    }

    /// Poll for `d`.
    pub fn gather(&mut self, d: Duration) -> Result<()> {
        let start = Instant::now();
        while start.elapsed() < d {
            self.poll()?;
            std::thread::sleep(Duration::from_millis(5));
        }
        Ok(())
    }
}

fn push(h: &mut VecDeque<f64>, v: f64) {
    if h.len() == HISTORY_LEN {
        h.pop_front();
    }
    h.push_back(v);
}
