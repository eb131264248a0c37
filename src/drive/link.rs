//! The commander's side of the command service: open it (one commander
//! per robot), find the controller and the plant's clock, send goals.

use super::verdict::Verdicts;
use anyhow::{bail, Context, Result};
use balbot_model::Goal;
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::CommanderPorts;
use balbot_wire::services::ServiceNames;
use balbot_wire::{motion_mode, state_flags, MotionCommand, StateSample, TorqueCommand};
use iceoryx2::port::update_connections::UpdateConnections;
use std::time::{Duration, Instant};

/// How often the link looks at the services while it waits.
const POLL: Duration = Duration::from_micros(500);

pub struct Link {
    ports: CommanderPorts,
    seq: u64,
    pub instance: String,
    /// The newest state and answer seen.
    pub state: Option<StateSample>,
    pub torque: Option<TorqueCommand>,
    /// What the controller made of this commander's commands, and whether
    /// each change is told on stderr as it comes (teleop shows it in its line).
    pub verdicts: Verdicts,
    pub announce: bool,
}

/// The wire form of a goal; `start_plant_time_ns` 0 means at once.
pub fn command(goal: &Goal, seq: u64, start_plant_time_ns: u64) -> MotionCommand {
    let mut c = MotionCommand { seq, publish_time_ns: monotonic_ns(), start_plant_time_ns, ..Default::default() };
    match *goal {
        Goal::Hold => c.mode = motion_mode::HOLD,
        Goal::Velocity { v_m_s, omega_rad_s } => {
            c.mode = motion_mode::VELOCITY;
            c.v_m_s = v_m_s;
            c.omega_rad_s = omega_rad_s;
        }
        Goal::Pose { x_m, y_m, theta_rad } => {
            c.mode = motion_mode::POSE;
            (c.x_m, c.y_m, c.theta_rad) = (x_m, y_m, theta_rad);
        }
        // Not a wire mode: scripts are validated to hold, velocity and pose.
        Goal::FigureEight { .. } => c.mode = u32::MAX,
    }
    c
}

impl Link {
    pub fn open(instance: &str) -> Result<Self> {
        let names = ServiceNames::new(instance)?;
        let ports = CommanderPorts::open("drive", &names)?;
        Ok(Self {
            ports,
            seq: 0,
            instance: instance.to_string(),
            state: None,
            torque: None,
            verdicts: Verdicts::default(),
            announce: true,
        })
    }

    /// Wait until a controller takes commands (its subscriber exists).
    pub fn wait_for_controller(&mut self, timeout_s: f64) -> Result<()> {
        let start = Instant::now();
        while !self.ports.controller_listening() {
            if start.elapsed().as_secs_f64() > timeout_s {
                bail!(
                    "no controller takes motion commands on robot `{}` within {timeout_s} s \
                     (is it running, with a scenario that has a [motion] table?)",
                    self.instance
                );
            }
            self.poll()?;
            std::thread::sleep(POLL);
        }
        // Hand the history (sent before the controller came) to it now.
        self.ports.command.update_connections().map_err(|e| anyhow::anyhow!("command connections: {e:?}"))?;
        Ok(())
    }

    /// Wait for the plant's first state: its clock is what scripts align to.
    pub fn wait_for_state(&mut self, timeout_s: f64) -> Result<StateSample> {
        let start = Instant::now();
        loop {
            self.poll()?;
            if let Some(s) = self.state {
                return Ok(s);
            }
            if start.elapsed().as_secs_f64() > timeout_s {
                bail!("robot `{}` publishes no state within {timeout_s} s (is the plant running?)", self.instance);
            }
            std::thread::sleep(POLL);
        }
    }

    /// Take the newest state and answer; keep the command connections fresh.
    pub fn poll(&mut self) -> Result<()> {
        while let Some(s) = self.ports.state.receive().context("receiving states")? {
            self.state = Some(*s);
        }
        while let Some(t) = self.ports.torque.receive().context("receiving torques")? {
            self.torque = Some(*t);
            for change in self.verdicts.observe(&t).into_iter().flatten().filter(|_| self.announce) {
                let at_s = self.state.map_or(0.0, |s| s.plant_time_s());
                balbot_runtime::tell!("balbot drive: at plant time {at_s:.3} s {change}");
            }
        }
        self.ports.command.update_connections().map_err(|e| anyhow::anyhow!("command connections: {e:?}"))?;
        Ok(())
    }

    /// The plant has ended its run (its last state was FINAL).
    pub fn plant_finished(&self) -> bool {
        self.state.is_some_and(|s| s.has(state_flags::FINAL))
    }

    pub fn send(&mut self, goal: &Goal, start_plant_time_ns: u64) -> Result<()> {
        self.verdicts.sending(self.torque.as_ref());
        self.seq += 1;
        let c = command(goal, self.seq, start_plant_time_ns);
        self.ports.command.send_copy(c).map_err(|e| anyhow::anyhow!("sending a command: {e:?}"))?;
        Ok(())
    }

    /// The closing line: what was sent and what the controller made of it.
    pub fn summary(&self, sent: usize) -> String {
        format!(
            "balbot drive: {sent} command(s) sent to robot `{}`: {} rejected, {} goal(s) capped by the controller",
            self.instance, self.verdicts.rejected, self.verdicts.capped
        )
    }

    pub fn sleep_poll(&mut self, d: Duration) -> Result<()> {
        std::thread::sleep(d);
        self.poll()
    }
}
