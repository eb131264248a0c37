//! The commander's side of the command service: open it (one commander
//! per robot), find the controller and the plant's clock, send goals —
//! on this machine, or (`--zenoh`) through the robot's bridge.

use super::verdict::Verdicts;
use anyhow::{bail, Context, Result};
use balbot_bridge::message::status_flags;
use balbot_bridge::remote::{Commander, Received, Remote, Telemetry};
use balbot_model::Goal;
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::CommanderPorts;
use balbot_wire::services::ServiceNames;
use balbot_wire::{motion_mode, state_flags, MotionCommand, StateSample, TorqueCommand};
use iceoryx2::port::update_connections::UpdateConnections;
use std::time::{Duration, Instant};

/// Through a bridge, a command not forwarded within this long means the
/// bridge drops this client's commands (or never gets them).
const CONFIRM: Duration = Duration::from_secs(2);

enum Port {
    Local(CommanderPorts),
    Remote {
        remote: Box<Remote>,
        telemetry: Box<Telemetry>,
        commander: Commander,
        first_sent: Option<Instant>,
        confirmed: bool,
    },
}

/// How often the link looks at the services while it waits.
const POLL: Duration = Duration::from_micros(500);

pub struct Link {
    port: Port,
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
    /// Robot `instance`, here or (with `--zenoh`) through its bridge.
    pub fn open(instance: &str, zenoh: &balbot_bridge::source::ZenohArgs) -> Result<Self> {
        let port = match balbot_bridge::source::connect(zenoh, instance)? {
            Some(remote) => Port::Remote {
                telemetry: Box::new(remote.telemetry()?),
                commander: remote.commander()?,
                remote: Box::new(remote),
                first_sent: None,
                confirmed: false,
            },
            None => Port::Local(CommanderPorts::open("drive", &ServiceNames::new(instance)?)?),
        };
        Ok(Self {
            port,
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
        while !self.controller_listening()? {
            if start.elapsed().as_secs_f64() > timeout_s {
                let through = match &self.port {
                    Port::Local(_) => String::new(),
                    Port::Remote { remote, telemetry, .. } if telemetry.status.is_none() => {
                        format!(": no status from a bridge at {} (is `balbot bridge` running?)", remote.endpoint.text())
                    }
                    Port::Remote { remote, .. } => format!(" (through its bridge at {})", remote.endpoint.text()),
                };
                bail!(
                    "no controller takes motion commands on robot `{}` within {timeout_s} s \
                     (is it running, with a scenario that has a [motion] table?){through}",
                    self.instance
                );
            }
            self.poll()?;
            std::thread::sleep(POLL);
        }
        // Hand the history (sent before the controller came) to it now.
        if let Port::Local(ports) = &self.port {
            ports.command.update_connections().map_err(|e| anyhow::anyhow!("command connections: {e:?}"))?;
        }
        Ok(())
    }

    /// Commands are sent through a bridge (so only live: a planned goal
    /// would outlive the link).
    pub fn is_remote(&self) -> bool {
        matches!(self.port, Port::Remote { .. })
    }

    /// A controller takes commands; through a bridge, as its status says
    /// (an error if the bridge takes none).
    fn controller_listening(&self) -> Result<bool> {
        match &self.port {
            Port::Local(ports) => Ok(ports.controller_listening()),
            Port::Remote { remote, telemetry, .. } => match telemetry.status {
                None => Ok(false),
                Some(s) if s.flags & status_flags::COMMANDS_ENABLED == 0 => bail!(
                    "the bridge at {} takes no commands for robot `{}` (it was started without --allow-commands)",
                    remote.endpoint.text(),
                    self.instance
                ),
                Some(s) => Ok(s.flags & status_flags::CONTROLLER_LISTENING != 0),
            },
        }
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
        match &mut self.port {
            Port::Local(ports) => {
                while let Some(s) = ports.state.receive().context("receiving states")? {
                    self.state = Some(*s);
                }
                while let Some(t) = ports.torque.receive().context("receiving torques")? {
                    observe(&mut self.verdicts, self.announce, self.state.as_ref(), &t);
                    self.torque = Some(*t);
                }
                ports.command.update_connections().map_err(|e| anyhow::anyhow!("command connections: {e:?}"))?;
            }
            Port::Remote { remote, telemetry, commander, first_sent, confirmed } => {
                let (state, torque, verdicts, announce) =
                    (&mut self.state, &mut self.torque, &mut self.verdicts, self.announce);
                telemetry.drain(|r| match r {
                    Received::State(s) => *state = Some(s),
                    Received::Torque(t) => {
                        observe(verdicts, announce, state.as_ref(), &t);
                        *torque = Some(t);
                    }
                    _ => {}
                });
                let status = telemetry.status;
                *confirmed |= status.is_some_and(|s| s.commander_id == commander.client_id);
                if !*confirmed && first_sent.is_some_and(|t| t.elapsed() > CONFIRM) {
                    let drops =
                        status.map_or("no status from it".to_string(), |s| balbot_bridge::cli::drops(&s.dropped));
                    bail!(
                        "no command of this client reached robot `{}` through the bridge at {} within {} s ({drops}): \
                         its access control drops the commands of a client without the credentials to command \
                         (give --zenoh-config with an operator's credentials: user and password, or certificate)",
                        self.instance,
                        remote.endpoint.text(),
                        CONFIRM.as_secs()
                    );
                }
            }
        }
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
        match &mut self.port {
            Port::Local(ports) => {
                ports.command.send_copy(c).map_err(|e| anyhow::anyhow!("sending a command: {e:?}"))?;
            }
            Port::Remote { commander, first_sent, .. } => {
                anyhow::ensure!(start_plant_time_ns == 0, "a planned goal is not sent through a bridge");
                commander.send(&c)?;
                first_sent.get_or_insert_with(Instant::now);
            }
        }
        Ok(())
    }

    /// The closing line: what was sent and what the controller made of it.
    pub fn summary(&self, sent: usize) -> String {
        format!(
            "balbot drive: {sent} command(s) sent to robot `{}`: {} rejected, {} goal(s) capped by the controller",
            self.instance, self.verdicts.rejected, self.verdicts.capped
        )
    }

    /// Through a bridge, wait until the bridge has forwarded a command of
    /// this client (an error within `CONFIRM` of the first if it does not):
    /// a short script must not end in "sent" when none was taken.
    pub fn confirm(&mut self) -> Result<()> {
        loop {
            match &self.port {
                Port::Remote { confirmed: false, first_sent: Some(_), .. } => self.sleep_poll(POLL)?,
                _ => return Ok(()),
            }
        }
    }

    pub fn sleep_poll(&mut self, d: Duration) -> Result<()> {
        std::thread::sleep(d);
        self.poll()
    }
}

/// Take an answer's verdict counts; tell each change (teleop shows them in its line).
fn observe(verdicts: &mut Verdicts, announce: bool, state: Option<&StateSample>, t: &TorqueCommand) {
    for change in verdicts.observe(t).into_iter().flatten().filter(|_| announce) {
        let at_s = state.map_or(0.0, |s| s.plant_time_s());
        balbot_runtime::tell!("balbot drive: at plant time {at_s:.3} s {change}");
    }
}
