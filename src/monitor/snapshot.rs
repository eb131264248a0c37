//! What the monitor knows of a robot: the newest samples of every
//! service, and the last seconds of α and τ for the sparklines.

use anyhow::{bail, Context, Result};
use balbot_wire::ports::MonitorPorts;
use balbot_wire::services::{self, ServiceNames};
use balbot_wire::{MotionCommand, StateSample, StatsSample, TorqueCommand};
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;
use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// A robot that publishes nothing for this long is not running.
pub const ATTACH_TIMEOUT: Duration = Duration::from_millis(1200);
/// The sparklines' history, sampled every `HISTORY_STEP_NS` of plant time.
pub const HISTORY_LEN: usize = 250;
pub const HISTORY_STEP_NS: u64 = 20_000_000;

pub struct Watch {
    pub instance: String,
    ports: MonitorPorts,
    commands: Subscriber<ipc::Service, MotionCommand, ()>,
    stats_plant: Subscriber<ipc::Service, StatsSample, ()>,
    stats_controller: Subscriber<ipc::Service, StatsSample, ()>,
    _services: (services::CommandService, services::StatsService, services::StatsService),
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
    pub fn attach(instance: &str) -> Result<Self> {
        let names = ServiceNames::new(instance)?;
        let ports = MonitorPorts::open("monitor", &names)?;
        let node = &ports.services.node;
        let cs = services::command_service(node, &names)?;
        let sp = services::stats_service(node, &names.stats_plant)?;
        let sc = services::stats_service(node, &names.stats_controller)?;
        let sub = |e| anyhow::anyhow!("subscriber: {e:?}");
        Ok(Self {
            instance: instance.to_string(),
            commands: cs.subscriber_builder().create().map_err(sub)?,
            stats_plant: sp.subscriber_builder().create().map_err(sub)?,
            stats_controller: sc.subscriber_builder().create().map_err(sub)?,
            _services: (cs, sp, sc),
            ports,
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
                    "robot `{}` is not running: no state on balbot/{}/state within {:.1} s",
                    self.instance,
                    self.instance,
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
        while let Some(s) = self.ports.state.receive().context("receiving states")? {
            let s = *s;
            on_state(&s);
            self.flags_seen |= s.flags;
            if s.plant_time_ns >= self.next_history_ns {
                push(&mut self.alpha_history, s.q[5]);
                push(&mut self.tau_history, (s.delivered_tau_nm[0] + s.delivered_tau_nm[1]) / 2.0);
                self.next_history_ns = s.plant_time_ns + HISTORY_STEP_NS;
            }
            self.state = Some(s);
        }
        while let Some(t) = self.ports.torque.receive().context("receiving torques")? {
            on_torque(&t);
            self.torque_flags_seen |= t.flags;
            self.torque = Some(*t);
        }
        while let Some(c) = self.commands.receive().context("receiving commands")? {
            on_command(&c);
            self.command = Some(*c);
        }
        while let Some(s) = self.stats_plant.receive().context("receiving plant stats")? {
            on_stats(&s);
            self.plant_stats = Some(*s);
        }
        while let Some(s) = self.stats_controller.receive().context("receiving controller stats")? {
            on_stats(&s);
            self.controller_stats = Some(*s);
        }
        Ok(())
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
