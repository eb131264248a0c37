//! `balbot check-plant -- CMD ARGS...`: the conformance checker for anything
//! that takes the plant's place. It plays the controller on a private robot
//! instance and takes the command's process through the contract phase by
//! phase — normal operation, torques it chooses (one beyond the peak), a
//! silent controller, its return, a second copy of the command, a clean
//! stop — and reports each point with the figure it measured and the
//! threshold it held it to. A plant that exits is noticed at once, with its
//! exit status and its last words.

pub mod checks;
pub mod cli;
pub mod peer;

pub use cli::{run, CheckPlantArgs};

use anyhow::{Context, Result};
use balbot_core::control::Controller;
use balbot_model::Scenario;
use balbot_wire::services::ServiceNames;
use balbot_wire::{state_flags, NO_COMMAND};
use checks::{check, Check};
use peer::{Answer, PlantProcess, StandIn};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How long the plant may take to publish its first state.
const START_LIMIT: Duration = Duration::from_secs(15);
/// Ticks of each plateau of chosen torques, and of over-limit commands.
const PLATEAU_TICKS: u64 = 40;
const OVER_LIMIT_TICKS: u64 = 5;
/// The most ticks over-limit commands are sent for.
const OVER_LIMIT_CAP: u64 = 10 * OVER_LIMIT_TICKS;
/// Plateau torque as a share of the peak: small enough to keep the robot up.
const PLATEAU_SHARE: f64 = 0.05;
/// An over-limit command [N·m]: beyond any drive a balancing robot has.
const OVER_LIMIT_NM: f64 = 1.0e3;
/// A second copy of the plant must refuse within this.
const REFUSAL_LIMIT: Duration = Duration::from_secs(5);

#[derive(Debug, Clone)]
pub struct CheckSpec {
    pub instance: String,
    /// The controller's scenario (robot, gains, reference).
    pub scenario: String,
    /// How long the plant is served normally before the other phases [s].
    pub duration_s: f64,
    /// The plant's watchdog: periods without a torque before safe mode.
    pub watchdog_periods: u64,
    /// Good commands that end safe mode.
    pub resume_after: u64,
    /// |α| beyond which the plant must say FALLEN [rad].
    pub fall_limit_rad: f64,
    /// The drive's peak torque [N·m]; None: the scenario robot's.
    pub peak_torque_nm: Option<f64>,
    /// Where the plant's output goes.
    pub log: PathBuf,
    pub command: Vec<String>,
}

/// A phase the plant did not live through: the failed point, and the end.
fn died(name: &'static str, e: anyhow::Error) -> Check {
    check(name, false, format!("{e:#}"))
}

/// Run the whole check; Err only for a checker that cannot start at all.
pub fn check_plant(spec: &CheckSpec) -> Result<Vec<Check>> {
    let names = ServiceNames::new(&spec.instance)?;
    let scenario = Scenario::load(&spec.scenario)?;
    let law = Controller::for_scenario(&scenario)
        .with_context(|| format!("{}: the controller's design", scenario.origin))?
        .context("the checker's scenario needs a controller")?;
    let peak = match spec.peak_torque_nm.or(scenario.robot.drive.and_then(|d| d.max_torque_nm)) {
        Some(p) => p,
        None => anyhow::bail!("{}: its robot has no peak torque: give --peak-torque", scenario.origin),
    };
    let mut standin = StandIn::open(&names, law)?;
    let mut plant = PlantProcess::start(&spec.command, &spec.instance, &spec.log)?;
    let mut checks = Vec::new();
    if !started(&mut standin, &mut plant, &mut checks) {
        return Ok(checks);
    }
    if let Err(e) = run_phases(spec, peak, &mut standin, &mut plant, &mut checks) {
        checks.push(died("the plant lives through the check", e));
    }
    Ok(checks)
}

/// A. The first state comes, or the plant's exit is told at once.
fn started(standin: &mut StandIn, plant: &mut PlantProcess, checks: &mut Vec<Check>) -> bool {
    let t0 = Instant::now();
    let c = match standin.serve(plant, START_LIMIT, &Answer::Law, |_| true) {
        Ok(true) => {
            check("starts publishing state", true, format!("first state after {:.2} s", t0.elapsed().as_secs_f64()))
        }
        Ok(false) => check("starts publishing state", false, format!("no state within {} s", START_LIMIT.as_secs())),
        Err(e) => check("starts publishing state", false, format!("{e:#}")),
    };
    let ok = c.passed;
    checks.push(c);
    ok
}

fn run_phases(
    spec: &CheckSpec,
    peak: f64,
    standin: &mut StandIn,
    plant: &mut PlantProcess,
    checks: &mut Vec<Check>,
) -> Result<()> {
    // B. Normal operation, served by the law.
    standin.serve(plant, Duration::from_secs_f64(spec.duration_s), &Answer::Law, |_| false)?;
    let normal = standin.seen.clone();
    checks.push(checks::rate("publishes at its configured rate", &normal));
    checks.push(checks::sequence(&normal));
    checks.push(checks::timestamps(&normal));
    checks.push(checks::answered_in_time(&normal));
    checks.push(checks::feedback_follows(&normal));

    // C. Torques the checker chooses: two plateaus, then over the peak.
    chosen_torques(peak, standin, plant, checks)?;
    standin.serve(plant, Duration::from_millis(300), &Answer::Law, |_| false)?;
    checks.push(checks::flags(&standin.seen, spec.watchdog_periods, spec.fall_limit_rad));

    // D. The controller goes away.
    let last_answered = standin.seen.last().map_or(0, |s| s.sample.seq);
    let from = standin.seen.len();
    let entered =
        standin.serve(plant, Duration::from_millis(500), &Answer::Silent, |s| s.has(state_flags::SAFE_MODE))?;
    standin.serve(plant, Duration::from_millis(300), &Answer::Silent, |_| false)?;
    let silence = &standin.seen[from..];
    checks.push(checks::safe_mode_entry(silence, last_answered, entered, spec.watchdog_periods));
    checks.push(checks::rate("keeps its rate while the controller is silent", silence));

    // E. The controller returns.
    standin.reset_law();
    let back_from = standin.seen.last().map_or(0, |s| s.sample.seq);
    let from = standin.seen.len();
    let recovered = standin.serve(plant, Duration::from_secs(1), &Answer::Law, |s| !s.has(state_flags::SAFE_MODE))?;
    let resumed_at = standin.seen.last().map_or(0, |s| s.sample.seq);
    checks.push(checks::recovery(&standin.seen[from..], recovered, back_from, resumed_at, spec.resume_after));
    standin.serve(plant, Duration::from_millis(300), &Answer::Law, |_| false)?;

    // F. A second copy of the same command on the same robot.
    checks.push(second_copy(spec, standin, plant)?);

    // G. Clean stop.
    plant.sigterm();
    let final_seen = standin.serve(plant, Duration::from_secs(5), &Answer::Law, |s| s.has(state_flags::FINAL));
    let final_seen = matches!(final_seen, Ok(true));
    let exit = plant.wait_exit(Duration::from_secs(5));
    checks.push(check(
        "stops cleanly on SIGTERM (FINAL state, exit 0)",
        final_seen && exit.as_ref().is_some_and(|e| e.status.success()),
        format!(
            "FINAL seen {final_seen}, {} (both needed within 5 s)",
            exit.map_or("still running 5 s after SIGTERM".to_string(), |e| balbot_harness::child::describe(&e.status))
        ),
    ));
    Ok(())
}

/// C: plateaus of known torque the delivered torque must reach, then
/// commands beyond the peak that must come back clamped and SATURATED.
/// Over-limit commands go on until `OVER_LIMIT_TICKS` of them are reported
/// applied in time (a busy host may make some miss), so that each one is
/// judged and none passes unseen.
fn chosen_torques(peak: f64, standin: &mut StandIn, plant: &mut PlantProcess, checks: &mut Vec<Check>) -> Result<()> {
    let base = standin.seen.last().map_or(0, |s| s.sample.seq) + 1;
    let level = PLATEAU_SHARE * peak;
    let huge_from = base + 2 * PLATEAU_TICKS;
    let choose = move |s: &balbot_wire::StateSample| -> [f64; 2] {
        let off = s.seq.saturating_sub(base);
        if off < PLATEAU_TICKS {
            [level, level]
        } else if off < 2 * PLATEAU_TICKS {
            [-level, -level]
        } else {
            [OVER_LIMIT_NM, OVER_LIMIT_NM]
        }
    };
    let from = standin.seen.len();
    // ... but for at most OVER_LIMIT_CAP ticks: a drive on its stand is
    // not sent over-limit torque for long.
    let cap = huge_from + OVER_LIMIT_CAP;
    let mut reported = 0;
    standin.serve(plant, Duration::from_secs(5), &Answer::Chosen(&choose), |s| {
        reported += u64::from(
            s.applied_seq != NO_COMMAND && s.applied_seq >= huge_from && !s.has(state_flags::DEADLINE_MISSED),
        );
        reported >= OVER_LIMIT_TICKS || s.seq + 1 >= cap
    })?;
    let end = standin.seen.last().map_or(huge_from, |s| s.sample.seq + 1).clamp(huge_from, cap);
    // The answers to the last chosen states are applied at the next ticks.
    standin.serve(plant, Duration::from_millis(20), &Answer::Law, |_| false)?;
    let phase = &standin.seen[from..];
    let plateaus = [(base, base + PLATEAU_TICKS - 1), (base + PLATEAU_TICKS, base + 2 * PLATEAU_TICKS - 1)];
    checks.push(checks::applies_chosen(phase, &plateaus));
    let huge: Vec<u64> = (huge_from..end).collect();
    checks.push(checks::saturates(phase, &huge, peak, OVER_LIMIT_TICKS as usize));
    Ok(())
}

/// F: a second copy must exit with a refusal, and the first run on.
fn second_copy(spec: &CheckSpec, standin: &mut StandIn, plant: &mut PlantProcess) -> Result<Check> {
    let mut second = plant.second_copy(&spec.instance)?;
    let t0 = Instant::now();
    let exit = second.wait_exit(REFUSAL_LIMIT);
    let before = standin.seen.len();
    standin.serve(plant, Duration::from_millis(300), &Answer::Law, |_| false)?;
    let kept = standin.seen.len() - before;
    let one_plant = standin.plants() == 1;
    // The last line says why it stopped (the first may be a banner or a warning).
    let last_line =
        |e: &peer::Exit| e.log_tail.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("(no output)").to_string();
    Ok(match exit {
        Some(e) if !e.status.success() => check(
            "refuses a second copy of itself on the same robot",
            kept > 0 && one_plant,
            format!(
                "the second copy exited with {} after {:.2} s (within {} s): \"{}\"; the first published {kept} states since",
                balbot_harness::child::describe(&e.status),
                t0.elapsed().as_secs_f64(),
                REFUSAL_LIMIT.as_secs(),
                last_line(&e)
            ),
        ),
        Some(e) => check(
            "refuses a second copy of itself on the same robot",
            false,
            format!("the second copy exited with {} (a refusal exits non-zero)", balbot_harness::child::describe(&e.status)),
        ),
        None => {
            second.stop();
            check(
                "refuses a second copy of itself on the same robot",
                false,
                format!("the second copy was still running after {} s (its log: {})", REFUSAL_LIMIT.as_secs(), second.log().display()),
            )
        }
    })
}

/// The table `balbot check-plant` prints.
pub fn render(checks: &[Check]) -> String {
    let mut out = String::new();
    for c in checks {
        let mut lines = c.figure.lines();
        out.push_str(&format!(
            "{:<4} {:<62} {}\n",
            if c.passed { "PASS" } else { "FAIL" },
            c.name,
            lines.next().unwrap_or("")
        ));
        for l in lines {
            out.push_str(&format!("{:>68}{l}\n", ""));
        }
    }
    let failed = checks.iter().filter(|c| !c.passed).count();
    out.push_str(&format!("{} passed, {} failed\n", checks.len() - failed, failed));
    out
}
