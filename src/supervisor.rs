//! `balbot run`'s supervisor: starts controller and plant, watches both
//! (their exit, and the robot through the observer), restarts a dead one
//! with back-off — ros2 launch's `respawn`, systemd's `Restart=on-failure` —
//! and tells what happened with tick numbers. A child that exits with
//! status 2 refused its configuration: restarting it would fail again, so
//! that ends the run.

use crate::launch::{spawn, LaunchSpec, Role};
use crate::observer::Observer;
use crate::status::StatusLine;
use anyhow::Result;
use balbot_harness::child::{describe, terminate};
use balbot_harness::exit::Exit;
use balbot_wire::clock::monotonic_ns;
use std::process::{Child, ExitStatus};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// After the plant is done, how long the controller may take to exit on its own.
const CONTROLLER_EXIT_GRACE: Duration = Duration::from_secs(5);
/// After SIGTERM, how long before SIGKILL.
const TERM_GRACE: Duration = Duration::from_secs(3);
/// First restart delay; it doubles per restart of the same role, up to the cap.
const FIRST_BACKOFF: Duration = Duration::from_millis(50);
const MAX_BACKOFF: Duration = Duration::from_secs(2);
/// How often the supervisor looks at its children.
const POLL: Duration = Duration::from_millis(5);

/// One thing the supervisor saw or did, at CLOCK_MONOTONIC `at_ns`.
#[derive(Debug, Clone, PartialEq)]
pub struct Happening {
    pub at_ns: u64,
    pub text: String,
}

/// How the supervised run ended.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub happenings: Vec<Happening>,
    /// Sessions started per role (1 without restarts).
    pub plant_sessions: u32,
    pub controller_sessions: u32,
    pub restarts: u32,
    /// Why the run failed (respawn budget spent, a configuration refused);
    /// None when it reached its end or its stop signal.
    pub failure: Option<String>,
    /// The exit status `balbot run` should end with.
    pub exit: Exit,
}

struct Supervisor<'a> {
    spec: &'a LaunchSpec,
    observer: Observer,
    status: StatusLine,
    happenings: Vec<Happening>,
    restarts: u32,
    started: [u32; 2],
    failure: Option<(String, Exit)>,
    /// Ticks the plant sessions so far covered (for the next one's duration),
    /// and how many of the observer's plant sessions that counts.
    ticks_done: u64,
    counted_plant_sessions: u64,
}

fn index(role: Role) -> usize {
    match role {
        Role::Plant => 0,
        Role::Controller => 1,
    }
}

impl Supervisor<'_> {
    fn note(&mut self, text: String) {
        self.status.println(&format!("balbot run: {text}"));
        self.happenings.push(Happening { at_ns: monotonic_ns(), text });
    }

    fn start(&mut self, role: Role, plant_duration_s: Option<f64>) -> Result<Child> {
        let n = self.started[index(role)];
        let child = spawn(self.spec, role, n, plant_duration_s)?;
        self.started[index(role)] += 1;
        Ok(child)
    }

    /// `role` exited with `status` while the run was on: restart it if the
    /// budget allows. Returns the new child, or None when the run must end.
    /// The program `role` runs (the plant's may be a hardware adapter).
    fn program(&self, role: Role) -> &'static str {
        match role {
            Role::Plant => self.spec.plant_program.binary,
            Role::Controller => role.binary(),
        }
    }

    fn on_death(&mut self, role: Role, status: ExitStatus, duration_left_s: Option<f64>) -> Result<Option<Child>> {
        let snap = self.observer.snapshot();
        let session = self.started[index(role)] - 1;
        let at = match role {
            Role::Plant => format!("at tick {}", snap.last_seq.map_or("-".into(), |s| s.to_string())),
            Role::Controller => format!(
                "at tick {} (its last answer was to tick {})",
                snap.last_seq.map_or("-".into(), |s| s.to_string()),
                snap.last_torque_seq.map_or("-".into(), |s| s.to_string())
            ),
        };
        self.note(format!("{} (session {session}) died {at}: {}", self.program(role), describe(&status)));
        let exit = status.code().and_then(Exit::of);
        if exit == Some(Exit::SlotHeld) {
            self.note(format!(
                "{}'s publisher slot is held by another process (its message above names it): \
                 retrying with back-off while the respawn budget lasts",
                self.program(role)
            ));
        }
        if exit == Some(Exit::BadInput) {
            self.failure = Some((
                format!("{} refused its configuration (exit 2); see its message above", self.program(role)),
                Exit::BadInput,
            ));
            return Ok(None);
        }
        if self.restarts >= self.spec.respawn {
            self.failure = Some((
                format!(
                    "{} died ({}) and the respawn budget ({} restart(s), --respawn) is spent",
                    self.program(role),
                    describe(&status),
                    self.spec.respawn
                ),
                Exit::Failed,
            ));
            return Ok(None);
        }
        let backoff = FIRST_BACKOFF.saturating_mul(1 << (self.started[index(role)] - 1).min(6)).min(MAX_BACKOFF);
        std::thread::sleep(backoff);
        self.restarts += 1;
        let child = self.start(role, duration_left_s)?;
        self.note(format!(
            "restarted {} as session {} after {} ms (restart {} of {})",
            self.program(role),
            self.started[index(role)] - 1,
            backoff.as_millis(),
            self.restarts,
            self.spec.respawn
        ));
        Ok(Some(child))
    }
}

/// Ticks a plant session covered, from the observer (the newest seq + 1).
fn covered(snap_last_seq: Option<u64>) -> u64 {
    snap_last_seq.map_or(0, |s| s + 1)
}

/// Run the supervised session set until the run ends; `stop` is the
/// launcher's own SIGINT/SIGTERM flag.
pub fn supervise(
    spec: &LaunchSpec,
    names: &balbot_wire::services::ServiceNames,
    total_ticks: Option<u64>,
    period_s: f64,
    stop: &AtomicBool,
) -> Result<Outcome> {
    let observer = Observer::start(names)?;
    let mut sup = Supervisor {
        spec,
        observer,
        status: StatusLine::new(),
        happenings: Vec::new(),
        restarts: 0,
        started: [0, 0],
        failure: None,
        ticks_done: 0,
        counted_plant_sessions: 0,
    };
    let mut controller = Some(sup.start(Role::Controller, None)?);
    let mut plant = match sup.start(Role::Plant, spec.duration_s) {
        Ok(p) => Some(p),
        Err(e) => {
            if let Some(c) = controller.as_mut() {
                let _ = terminate(c, TERM_GRACE);
            }
            return Err(e);
        }
    };
    let mut stopping = false;
    let mut seen_controller_sessions = 0;
    while let Some(p) = plant.as_mut() {
        let snap = sup.observer.snapshot();
        sup.status.update(&snap, sup.restarts);
        if snap.controller_sessions > seen_controller_sessions {
            if seen_controller_sessions > 0 {
                sup.note(format!(
                    "controller session {} answers from tick {}",
                    snap.controller_sessions - 1,
                    snap.first_torque_seq.map_or("-".into(), |s| s.to_string())
                ));
            }
            seen_controller_sessions = snap.controller_sessions;
        }
        if stop.load(Ordering::Relaxed) && !stopping {
            // The plant ends the run with a FINAL state; the controller follows it.
            stopping = true;
            balbot_harness::child::signal(p, libc::SIGTERM);
        }
        if let Some(status) = p.try_wait()? {
            if status.success() || stopping {
                plant = None;
                break;
            }
            if snap.plant_sessions > sup.counted_plant_sessions {
                sup.counted_plant_sessions = snap.plant_sessions;
                sup.ticks_done += covered(snap.last_seq);
            }
            let left = total_ticks.map(|t| t.saturating_sub(sup.ticks_done));
            if left == Some(0) {
                sup.note("the dead plant had covered the whole run".into());
                plant = None;
                break;
            }
            plant = sup.on_death(Role::Plant, status, left.map(|t| t as f64 * period_s).or(Some(0.0)))?;
            continue;
        }
        if let Some(c) = controller.as_mut() {
            if let Some(status) = c.try_wait()? {
                if status.success() {
                    // It answered the final state (or was told to stop): done, not dead.
                    controller = None;
                    continue;
                }
                controller = sup.on_death(Role::Controller, status, None)?;
                if controller.is_none() {
                    // The run cannot go on: end the plant's run cleanly.
                    let _ = terminate(p, TERM_GRACE);
                    plant = None;
                    break;
                }
            }
        }
        std::thread::sleep(POLL);
    }
    if let Some(mut p) = plant.take() {
        let _ = terminate(&mut p, TERM_GRACE);
    }
    // The controller exits by itself after the plant's final state; if the
    // plant failed before sending one, stop it.
    if let Some(mut c) = controller.take() {
        let grace = if sup.failure.is_none() { CONTROLLER_EXIT_GRACE } else { Duration::ZERO };
        let exited = balbot_harness::child::wait_for(&mut c, grace)?;
        if exited.is_none() {
            let _ = terminate(&mut c, TERM_GRACE);
        } else if let Some(status) = exited.filter(|s| !s.success()) {
            sup.note(format!("balbot-controller ended with {}", describe(&status)));
        }
    }
    sup.status.finish();
    let (failure, exit) = match sup.failure.take() {
        Some((why, exit)) => (Some(why), exit),
        None => (None, Exit::Ok),
    };
    Ok(Outcome {
        happenings: sup.happenings,
        plant_sessions: sup.started[0],
        controller_sessions: sup.started[1],
        restarts: sup.restarts,
        failure,
        exit,
    })
}
