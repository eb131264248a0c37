//! `balbot replay FILE.mcap`: the recorded states, in order, played to a
//! controller in lockstep on a private instance — balbot's own
//! `balbot-controller` by default, any build with `--controller CMD` — and
//! its torques compared with the recorded ones, bit for bit. The
//! controller runs exactly as on the robot (same binary, same screening),
//! so a difference is a difference in the controller, not in the harness.
//!
//! What the controller did on its own clock is not in the states: an
//! outage it noticed (the plant silent for its outage limit) re-initialised
//! η_r, and its outer loops too when the outage was longer than
//! `GOAL_MEMORY_NS`. The recorded answer says so (REINITIALISED on a state
//! that is not SAFE_MODE), the recorded receive times say how long it was,
//! and the harness re-creates it: η_r alone by sending that state flagged
//! SAFE_MODE (which restarts the law and nothing else), everything by
//! sending it from a new publisher, a new session.

use crate::record::reader::{self, Recording};
use anyhow::{anyhow, bail, Context, Result};
use balbot_wire::clock::monotonic_ns;
use balbot_wire::ports::PlantPorts;
use balbot_wire::services::ServiceNames;
use balbot_wire::wait::{EventWait, Wake};
use balbot_wire::{state_flags, torque_flags, StateSample, TorqueCommand};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How long a controller may take to connect, and to answer one state.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);
const ANSWER_TIMEOUT_NS: u64 = 5_000_000_000;

/// What a replay found.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    pub compared: usize,
    pub differ: usize,
    /// The first difference, described.
    pub first: Option<String>,
    /// Sessions restarted where the recorded controller restarted on its own.
    pub sessions: usize,
}

/// The scenario argument for the controller: a built-in's name, or the
/// recorded file text written next to the replay's output.
fn scenario_arg(rec: &Recording, file: &Path, work: &Path) -> Result<String> {
    let Some(name) = rec.metadata.get("scenario") else {
        bail!("{}: the recording names no scenario (record with `balbot run --record`)", file.display());
    };
    if balbot_model::builtin::scenario_text(name).is_some() {
        return Ok(name.clone());
    }
    let text = rec.metadata.get("scenario_toml").ok_or_else(|| {
        anyhow!("{}: scenario `{name}` is not built in and its text was not recorded", file.display())
    })?;
    let path = work.join("recorded-scenario.toml");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path.display().to_string())
}

fn spawn_controller(binary: &Path, scenario: &str, instance: &str, out: &Path) -> Result<Child> {
    Command::new(binary)
        .args([scenario, "--instance", instance, "--wait", "event", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("starting the controller {}", binary.display()))
}

fn same(a: &TorqueCommand, b: &TorqueCommand) -> Option<String> {
    let pairs = [
        ("tau_nm[0]", a.tau_nm[0], b.tau_nm[0]),
        ("tau_nm[1]", a.tau_nm[1], b.tau_nm[1]),
        ("alpha_d_rad", a.alpha_d_rad, b.alpha_d_rad),
        ("e_alpha_rad", a.e_alpha_rad, b.e_alpha_rad),
    ];
    for (name, x, y) in pairs {
        if x.to_bits() != y.to_bits() {
            return Some(format!("{name}: recorded {x:e}, replayed {y:e}"));
        }
    }
    (a.flags != b.flags).then(|| format!("flags: recorded {:#x}, replayed {:#x}", a.flags, b.flags))
}

/// Replay `file` against `controller` (default: the sibling `balbot-controller`).
pub fn replay(file: &Path, controller: Option<&Path>, lenient: bool) -> Result<Outcome> {
    let rec = reader::read(file, lenient)?;
    if rec.states.is_empty() {
        bail!("{}: no states recorded", file.display());
    }
    let work = std::env::temp_dir().join(format!("balbot-replay-{}", std::process::id()));
    std::fs::create_dir_all(&work).with_context(|| format!("creating {}", work.display()))?;
    let scenario = scenario_arg(&rec, file, &work)?;
    let binary: PathBuf = match controller {
        Some(c) => c.to_path_buf(),
        None => balbot_harness::binaries::sibling("balbot-controller").map_err(anyhow::Error::msg)?,
    };
    let instance = format!("replay-{}", std::process::id());
    let names = ServiceNames::new(&instance)?;
    let mut plant = Some(PlantPorts::open("replay", &names)?);
    let mut child = spawn_controller(&binary, &scenario, &instance, &work.join("controller"))?;
    let outcome = serve(&mut plant, &names, &rec, &mut child);
    let _ = child.kill();
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&work);
    outcome
}

fn wait_connected(plant: &PlantPorts, child: &mut Child) -> Result<()> {
    let start = Instant::now();
    while !plant.services.controller_connected() {
        if let Some(status) = child.try_wait()? {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut err);
            }
            bail!("the controller exited ({status}) before connecting: {}", err.trim());
        }
        if start.elapsed() > CONNECT_TIMEOUT {
            bail!("the controller did not connect within {CONNECT_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    Ok(())
}

/// What the recorded controller restarted on its own (not for the plant's SAFE_MODE).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Restart {
    Nothing,
    /// η_r: the same plant back within `GOAL_MEMORY_NS`.
    Law,
    /// η_r and the outer loops: a longer outage, or a new plant.
    Everything,
}

/// What the recorded answer to `state` says the controller restarted, the
/// state and answer before it (in recorded order) telling which.
fn restart_of(
    state: &StateSample,
    answer: Option<&TorqueCommand>,
    before: Option<(&StateSample, &TorqueCommand)>,
) -> Restart {
    let Some(prev) = before else { return Restart::Nothing };
    let Some(answer) = answer.filter(|t| t.flags & torque_flags::REINITIALISED != 0) else { return Restart::Nothing };
    // A new plant (its seq starts again) resets everything, SAFE_MODE or not.
    if state.seq <= prev.0.seq {
        return Restart::Everything;
    }
    // A SAFE_MODE state restarts the law by itself (and is replayed as it is).
    if state.has(state_flags::SAFE_MODE) {
        return Restart::Nothing;
    }
    let gap_ns = answer.receive_time_ns.saturating_sub(prev.1.receive_time_ns);
    if gap_ns > balbot_core::control::tick::GOAL_MEMORY_NS {
        Restart::Everything
    } else {
        Restart::Law
    }
}

fn ports(p: &Option<PlantPorts>) -> Result<&PlantPorts> {
    p.as_ref().ok_or_else(|| anyhow!("no plant ports"))
}

fn serve(plant: &mut Option<PlantPorts>, names: &ServiceNames, rec: &Recording, child: &mut Child) -> Result<Outcome> {
    wait_connected(ports(plant)?, child)?;
    let recorded: HashMap<u64, TorqueCommand> = rec.torques.iter().map(|t| (t.seq, *t)).collect();
    let mut out = Outcome { compared: 0, differ: 0, first: None, sessions: 0 };
    let last = rec.states.len() - 1;
    let mut before: Option<(&StateSample, &TorqueCommand)> = None;
    for (i, state) in rec.states.iter().enumerate() {
        let restart = restart_of(state, recorded.get(&state.seq), before);
        if let Some(t) = recorded.get(&state.seq) {
            before = Some((state, t));
        }
        if restart == Restart::Everything {
            // One state publisher per service: the old one goes first. The
            // replay is its controller's operator: its word (SIGUSR1) lets
            // the controller pair with the new publisher.
            *plant = None;
            balbot_harness::child::signal(child, libc::SIGUSR1);
            *plant = Some(PlantPorts::open("replay", names)?);
            out.sessions += 1;
        }
        let p = ports(plant)?;
        let mut s = *state;
        s.publish_time_ns = monotonic_ns();
        s.flags |= state_flags::LOCKSTEP;
        if restart == Restart::Law {
            s.flags |= state_flags::SAFE_MODE;
        }
        if i == last {
            s.flags |= state_flags::FINAL;
        }
        p.state.send_copy(s).map_err(|e| anyhow!("publishing state {}: {e:?}", s.seq))?;
        p.state_ready.notify().map_err(|e| anyhow!("notify: {e:?}"))?;
        let answer = answer(p, s.seq)?;
        if let Some(original) = recorded.get(&s.seq) {
            out.compared += 1;
            if let Some(d) = same(original, &answer) {
                out.differ += 1;
                out.first.get_or_insert(format!("state {} (plant time {:.3} s): {d}", s.seq, s.plant_time_s()));
            }
        }
    }
    Ok(out)
}

fn answer(plant: &PlantPorts, seq: u64) -> Result<TorqueCommand> {
    let deadline = monotonic_ns() + ANSWER_TIMEOUT_NS;
    loop {
        while let Some(t) = plant.torque.receive().map_err(|e| anyhow!("receiving torque: {e:?}"))? {
            if t.seq == seq {
                return Ok(*t);
            }
        }
        if EventWait::PRECISE.until(&plant.torque_ready, deadline) == Wake::Deadline && monotonic_ns() >= deadline {
            bail!("the controller did not answer state {seq} within 5 s");
        }
    }
}

/// `balbot replay --publish`: the recorded states and torques onto robot
/// `instance`'s services, paced as recorded (divided by `speed`), re-stamped
/// with the current clock: a monitor, recorder or bridge can be developed
/// without a robot. Returns the samples published.
pub fn publish(file: &Path, instance: &str, speed: f64, lenient: bool) -> Result<usize> {
    let rec = reader::read(file, lenient)?;
    let names = ServiceNames::new(instance)?;
    let services = balbot_wire::ports::Services::open("replay-publisher", &names)?;
    fn port<E: std::fmt::Debug>(e: E) -> anyhow::Error {
        anyhow!("{e:?}")
    }
    let states = services.state.publisher_builder().create().map_err(port)?;
    let torques = services.torque.publisher_builder().create().map_err(port)?;
    let ready = services.state_ready.notifier_builder().create().map_err(port)?;
    // Both streams in recorded order, by their publish times.
    let mut events: Vec<(u64, Option<usize>, Option<usize>)> =
        rec.states.iter().enumerate().map(|(i, s)| (s.publish_time_ns, Some(i), None)).collect();
    events.extend(rec.torques.iter().enumerate().map(|(i, t)| (t.publish_time_ns, None, Some(i))));
    events.sort_by_key(|e| e.0);
    let Some(first) = events.first().map(|e| e.0) else { bail!("{}: nothing recorded", file.display()) };
    let start = monotonic_ns();
    for (t, s, q) in &events {
        let due = start + ((t - first) as f64 / speed) as u64;
        balbot_wire::clock::sleep_until_ns(due);
        let now = monotonic_ns();
        if let Some(i) = s {
            let mut sample = rec.states[*i];
            sample.publish_time_ns = now;
            states.send_copy(sample).map_err(port)?;
            ready.notify().map_err(port)?;
        }
        if let Some(i) = q {
            let mut sample = rec.torques[*i];
            sample.publish_time_ns = now;
            torques.send_copy(sample).map_err(port)?;
        }
    }
    Ok(events.len())
}
