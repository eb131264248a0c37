//! The checker's two peers: the plant under test, a child process whose
//! exit and messages are watched all along, and the stand-in controller on
//! the plant's private robot instance, which answers (with balbot's law, or
//! with torques the check chooses) or stays silent, and keeps every state.

use anyhow::{anyhow, bail, Context, Result};
use balbot_core::control::Controller;
use balbot_model::RobotState;
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::ControllerPorts;
use balbot_wire::services::ServiceNames;
use balbot_wire::wait::EventWait;
use balbot_wire::{StateSample, TorqueCommand};
use iceoryx2::prelude::PortFactory;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::Duration;

/// Lines of the plant's log shown when it fails.
const LOG_TAIL_LINES: usize = 12;

/// A state as the checker saw it, and what it answered.
#[derive(Debug, Clone, Copy)]
pub struct Seen {
    pub sample: StateSample,
    pub receive_ns: u64,
    /// The torque sent in answer [N·m]; None when silent.
    pub sent: Option<[f64; 2]>,
}

/// How the stand-in controller answers a state.
pub enum Answer<'a> {
    /// balbot's law, as the controller would.
    Law,
    /// Not at all: the controller is gone.
    Silent,
    /// A torque the check chooses, by state.
    Chosen(&'a dyn Fn(&StateSample) -> [f64; 2]),
}

/// The plant under test: a child process, its output in a log file.
pub struct PlantProcess {
    child: Child,
    command: Vec<String>,
    log: PathBuf,
}

/// How a plant process ended, with its last words.
#[derive(Debug, Clone)]
pub struct Exit {
    pub status: ExitStatus,
    pub log_tail: String,
}

impl Exit {
    pub fn describe(&self) -> String {
        let tail = if self.log_tail.trim().is_empty() { "(no output)".to_string() } else { self.log_tail.clone() };
        format!("exited with {}; its output:\n{tail}", balbot_harness::child::describe(&self.status))
    }
}

impl PlantProcess {
    /// Start `command` on robot `instance` (passed as `BALBOT_INSTANCE`),
    /// its stdout and stderr into `log`.
    pub fn start(command: &[String], instance: &str, log: &Path) -> Result<Self> {
        let (program, args) = command.split_first().context("no plant command given after --")?;
        let file = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
        let child = Command::new(program)
            .args(args)
            .env("BALBOT_INSTANCE", instance)
            .stdout(file.try_clone()?)
            .stderr(file)
            .stdin(Stdio::null())
            .spawn()
            .with_context(|| format!("starting `{program}`"))?;
        Ok(Self { child, command: command.to_vec(), log: log.to_path_buf() })
    }

    /// Another copy of the same command, with its own log.
    pub fn second_copy(&self, instance: &str) -> Result<Self> {
        Self::start(&self.command, instance, &self.log.with_extension("second.log"))
    }

    pub fn log(&self) -> &Path {
        &self.log
    }

    /// It has exited (then how), or None while it runs.
    pub fn exited(&mut self) -> Option<Exit> {
        let status = self.child.try_wait().ok()??;
        Some(Exit { status, log_tail: log_tail(&self.log) })
    }

    /// Wait up to `limit` for it to exit by itself.
    pub fn wait_exit(&mut self, limit: Duration) -> Option<Exit> {
        let status = balbot_harness::child::wait_for(&mut self.child, limit).ok()??;
        Some(Exit { status, log_tail: log_tail(&self.log) })
    }

    /// SIGTERM now (the clean stop being checked).
    pub fn sigterm(&self) {
        balbot_harness::child::signal(&self.child, libc::SIGTERM);
    }

    /// Stop it however it takes: SIGTERM, then SIGKILL.
    pub fn stop(&mut self) {
        let _ = balbot_harness::child::terminate(&mut self.child, Duration::from_secs(3));
    }
}

impl Drop for PlantProcess {
    fn drop(&mut self) {
        if self.exited().is_none() {
            self.stop();
        }
    }
}

fn log_tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    lines[lines.len().saturating_sub(LOG_TAIL_LINES)..].join("\n")
}

/// The stand-in controller.
pub struct StandIn {
    ports: ControllerPorts,
    law: Controller,
    pub seen: Vec<Seen>,
}

impl StandIn {
    pub fn open(names: &ServiceNames, law: Controller) -> Result<Self> {
        let ports = ControllerPorts::open("checker", names)?;
        if ports.services.plant_connected() {
            bail!("robot instance `{}` already has a state publisher: pick a free --instance", names.instance);
        }
        Ok(Self { ports, law, seen: Vec::with_capacity(100_000) })
    }

    /// Forget the law's reference (after a silence the plant's state drifted).
    pub fn reset_law(&mut self) {
        self.law.reset();
    }

    /// Serve states for `duration`, answering as `answer` says, until `until`
    /// holds for one (true) or the time is up (false). Errs at once if the
    /// plant process exits.
    pub fn serve(
        &mut self,
        plant: &mut PlantProcess,
        duration: Duration,
        answer: &Answer<'_>,
        mut until: impl FnMut(&StateSample) -> bool,
    ) -> Result<bool> {
        let end = monotonic_ns() + duration.as_nanos() as u64;
        while monotonic_ns() < end {
            while let Ok(Some(sample)) = self.ports.state.receive() {
                let s = *sample;
                let receive_ns = monotonic_ns();
                let sent = self.answer(&s, receive_ns, answer)?;
                self.seen.push(Seen { sample: s, receive_ns, sent });
                if until(&s) {
                    return Ok(true);
                }
            }
            if let Some(exit) = plant.exited() {
                return Err(anyhow!("the plant {}", exit.describe()));
            }
            EventWait::PRECISE.until(&self.ports.state_ready, monotonic_ns() + 1_000_000);
        }
        Ok(false)
    }

    fn answer(&mut self, s: &StateSample, receive_ns: u64, answer: &Answer<'_>) -> Result<Option<[f64; 2]>> {
        let (tau, trace) = match answer {
            Answer::Silent => return Ok(None),
            Answer::Law => {
                let out = self.law.step(&RobotState::from_arrays(&s.q, &s.eta, s.alpha_dot), s.plant_time_s());
                (out.tau_nm.into(), Some(out))
            }
            Answer::Chosen(f) => (f(s), None),
        };
        let cmd = TorqueCommand {
            seq: s.seq,
            tau_nm: tau,
            receive_time_ns: receive_ns,
            publish_time_ns: monotonic_ns(),
            alpha_d_rad: trace.map_or(0.0, |o| o.alpha_d_rad),
            e_alpha_rad: trace.map_or(0.0, |o| o.e_alpha_rad),
            e_eta_rad_s: trace.map_or([0.0; 2], |o| o.e_eta_rad_s.into()),
            ..TorqueCommand::default()
        };
        self.ports.torque.send_copy(cmd).map_err(|e| anyhow!("send torque: {e:?}"))?;
        self.ports.torque_ready.notify().map_err(|e| anyhow!("notify: {e:?}"))?;
        Ok(Some(tau))
    }

    /// The plant's state publisher is still the same one (a second copy did
    /// not take over or break it).
    pub fn plants(&self) -> usize {
        self.ports.services.state.dynamic_config().number_of_publishers()
    }
}
