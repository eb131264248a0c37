//! `balbot check-plant -- CMD ARGS...`: the conformance checker for anything
//! that takes the plant's place. It plays the controller (balbot's real law)
//! against the command's process on a private robot instance and checks the
//! plant contract point by point, each with the figure it measured.

use anyhow::{bail, Context, Result};
use balbot_controller::Controller;
use balbot_interfaces::clock::monotonic_ns;
use balbot_interfaces::services::{self, ServiceNames};
use balbot_interfaces::wait::EventWait;
use balbot_interfaces::wire::{state_flags, StateSample, TorqueCommand};
use balbot_interfaces::Scenario;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::prelude::*;
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

/// Share of ticks a conforming plant must see answered in time while the
/// checker answers every state at once.
pub const MIN_ANSWERED_SHARE: f64 = 0.95;
/// Tolerance on the publishing rate (median interval vs period).
pub const RATE_TOLERANCE: f64 = 0.05;
/// Periods beyond `resume_after` a plant may take to leave safe mode once
/// answers return: answers that miss their deadline on a loaded host
/// restart the plant's count of good commands.
pub const RESUME_SLACK_PERIODS: u64 = 10;

#[derive(Debug, Clone)]
pub struct CheckSpec {
    pub instance: String,
    /// The controller's scenario (robot, gains, reference).
    pub scenario: String,
    /// The plant's watchdog: periods without a torque before safe mode.
    pub watchdog_periods: u64,
    /// Good commands that end safe mode.
    pub resume_after: u64,
    /// Where the plant's output goes (its stdout/stderr as plant.log).
    pub log: PathBuf,
    pub command: Vec<String>,
}

/// One point of the contract.
#[derive(Debug, Clone)]
pub struct Check {
    pub name: &'static str,
    pub passed: bool,
    pub figure: String,
}

/// A state as the checker saw it.
#[derive(Debug, Clone, Copy)]
struct Seen {
    sample: StateSample,
    receive_ns: u64,
}

struct Checker {
    state_sub: iceoryx2::port::subscriber::Subscriber<ipc::Service, StateSample, ()>,
    state_ready: iceoryx2::port::listener::Listener<ipc::Service>,
    torque_pub: iceoryx2::port::publisher::Publisher<ipc::Service, TorqueCommand, ()>,
    torque_ready: iceoryx2::port::notifier::Notifier<ipc::Service>,
    state_service: services::StateService,
    controller: Controller,
    seen: Vec<Seen>,
    _torque_service: services::TorqueService,
    _events: (services::EventService, services::EventService),
    _node: iceoryx2::node::Node<ipc::Service>,
}

impl Checker {
    fn new(names: &ServiceNames, controller: Controller) -> Result<Self> {
        let node = services::create_node("checker", names)?;
        let state_service = services::state_service(&node, names)?;
        let torque_service = services::torque_service(&node, names)?;
        let state_event = services::event_service(&node, &names.state_ready)?;
        let torque_event = services::event_service(&node, &names.torque_ready)?;
        let state_sub = state_service.subscriber_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let state_ready = state_event.listener_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let torque_ready = torque_event.notifier_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let torque_pub = torque_service.publisher_builder().create().map_err(|e| anyhow::anyhow!("{e:?}"))?;
        Ok(Self {
            state_sub,
            state_ready,
            torque_pub,
            torque_ready,
            state_service,
            controller,
            seen: Vec::with_capacity(100_000),
            _torque_service: torque_service,
            _events: (state_event, torque_event),
            _node: node,
        })
    }

    /// Serve (or ignore) states for `duration`, or until `until` holds for one.
    fn serve(&mut self, duration: Duration, answer: bool, mut until: impl FnMut(&StateSample) -> bool) -> Result<bool> {
        let end = monotonic_ns() + duration.as_nanos() as u64;
        while monotonic_ns() < end {
            while let Ok(Some(sample)) = self.state_sub.receive() {
                let s = *sample;
                let receive_ns = monotonic_ns();
                if answer {
                    let out = self.controller.step(&s.state(), s.plant_time_s());
                    let cmd = TorqueCommand {
                        seq: s.seq,
                        tau_nm: out.tau_nm.into(),
                        receive_time_ns: receive_ns,
                        publish_time_ns: monotonic_ns(),
                        alpha_d_rad: out.alpha_d_rad,
                        e_alpha_rad: out.e_alpha_rad,
                        e_eta_rad_s: out.e_eta_rad_s.into(),
                        flags: 0,
                        reserved: 0,
                    };
                    self.torque_pub.send_copy(cmd).map_err(|e| anyhow::anyhow!("send torque: {e:?}"))?;
                    self.torque_ready.notify().map_err(|e| anyhow::anyhow!("notify: {e:?}"))?;
                }
                self.seen.push(Seen { sample: s, receive_ns });
                if until(&s) {
                    return Ok(true);
                }
            }
            EventWait::PRECISE.until(&self.state_ready, monotonic_ns() + 1_000_000);
        }
        Ok(false)
    }
}

fn check(name: &'static str, passed: bool, figure: String) -> Check {
    Check { name, passed, figure }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

fn terminate(child: &mut Child) -> Option<std::process::ExitStatus> {
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    for _ in 0..500 {
        if let Ok(Some(status)) = child.try_wait() {
            return Some(status);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

/// Run the whole check; Err only for a checker that cannot start at all.
pub fn check_plant(spec: &CheckSpec) -> Result<Vec<Check>> {
    let Some((program, args)) = spec.command.split_first() else { bail!("no plant command given after --") };
    let names = ServiceNames::new(&spec.instance)?;
    let scenario = Scenario::load(&spec.scenario)?;
    let controller = Controller::for_scenario(&scenario).context("the checker's scenario needs a controller")?;
    let mut checker = Checker::new(&names, controller)?;
    if checker.state_service.dynamic_config().number_of_publishers() > 0 {
        bail!("robot instance `{}` already has a state publisher: pick a free --instance", spec.instance);
    }
    let log = std::fs::File::create(&spec.log).with_context(|| format!("creating {}", spec.log.display()))?;
    let mut child = Command::new(program)
        .args(args)
        .env("BALBOT_INSTANCE", &spec.instance)
        .stdout(log.try_clone()?)
        .stderr(log)
        .stdin(Stdio::null())
        .spawn()
        .with_context(|| format!("starting `{program}`"))?;
    let mut checks = Vec::new();

    // A. Normal operation.
    let started = checker.serve(Duration::from_secs(15), true, |_| true)?;
    checks.push(check(
        "starts publishing state",
        started,
        if started { "first state received".into() } else { "no state within 15 s".into() },
    ));
    if !started {
        let _ = terminate(&mut child);
        return Ok(checks);
    }
    checker.serve(Duration::from_secs(2), true, |_| false)?;
    let normal: Vec<Seen> = checker.seen.clone();
    let period_ns = normal[0].sample.period_ns;
    let mut intervals: Vec<f64> =
        normal.windows(2).map(|w| w[1].sample.publish_time_ns as f64 - w[0].sample.publish_time_ns as f64).collect();
    let med = median(&mut intervals);
    let rate_ok = period_ns > 0 && ((med - period_ns as f64) / period_ns as f64).abs() < RATE_TOLERANCE;
    checks.push(check(
        "publishes at its configured rate",
        rate_ok,
        format!(
            "median interval {:.1} us for a {:.1} us period over {} states",
            med / 1e3,
            period_ns as f64 / 1e3,
            normal.len()
        ),
    ));
    let mut back = 0;
    let (mut unflagged_gaps, mut skips, mut skipped_ticks) = (0, 0, 0);
    for w in normal.windows(2) {
        let (a, b) = (&w[0].sample, &w[1].sample);
        if b.seq <= a.seq {
            back += 1;
        } else if b.seq > a.seq + 1 {
            // A plant that woke whole periods late skips ticks and says so.
            if b.has(state_flags::SKIPPED) {
                skips += 1;
                skipped_ticks += b.seq - a.seq - 1;
            } else {
                unflagged_gaps += 1;
            }
        }
    }
    checks.push(check(
        "seq increasing by one, or a flagged skip",
        back == 0 && unflagged_gaps == 0,
        format!(
            "{} steps: {back} repeated or backwards, {unflagged_gaps} gaps without SKIPPED; \
             {skips} overrun(s) skipped {skipped_ticks} tick(s) (flagged SKIPPED)",
            normal.len().saturating_sub(1)
        ),
    ));
    let monotonic = normal.windows(2).all(|w| w[1].sample.publish_time_ns >= w[0].sample.publish_time_ns);
    let plausible = normal
        .iter()
        .all(|s| s.receive_ns >= s.sample.publish_time_ns && s.receive_ns - s.sample.publish_time_ns < 1_000_000_000);
    let plant_time = normal.iter().all(|s| s.sample.plant_time_ns == s.sample.seq * s.sample.period_ns);
    let worst_age = normal.iter().map(|s| s.receive_ns.saturating_sub(s.sample.publish_time_ns)).max().unwrap_or(0);
    checks.push(check(
        "time stamps monotonic and plausible",
        monotonic && plausible && plant_time,
        format!("monotonic {monotonic}, publish <= receive < 1 s {plausible} (oldest {:.1} us), plant time = seq x period {plant_time}", worst_age as f64 / 1e3),
    ));
    let judged = &normal[normal.len().min(10)..];
    let on_time = judged.iter().filter(|s| !s.sample.has(state_flags::DEADLINE_MISSED)).count();
    let share = on_time as f64 / judged.len().max(1) as f64;
    checks.push(check(
        "applies each answered torque (echoed seq, no DEADLINE_MISSED)",
        share >= MIN_ANSWERED_SHARE,
        format!("{:.2} % of {} answered ticks applied in time", share * 100.0, judged.len()),
    ));
    // SAFE_MODE while served is right only after `watchdog_periods` misses in
    // a row (a stalled host); anything else is a plant bug.
    let mut unjustified_safe = 0;
    let mut misses_in_row = 0u64;
    let mut was_safe = false;
    for s in &normal {
        let safe = s.sample.has(state_flags::SAFE_MODE);
        if safe && !was_safe && misses_in_row < spec.watchdog_periods.saturating_sub(1) {
            unjustified_safe += 1;
        }
        misses_in_row = if s.sample.has(state_flags::DEADLINE_MISSED) { misses_in_row + 1 } else { 0 };
        was_safe = safe;
    }
    let lockstep = normal.iter().any(|s| s.sample.has(state_flags::LOCKSTEP));
    let fallen_consistent =
        normal.iter().all(|s| s.sample.has(state_flags::FALLEN) == (s.sample.q[5].abs() > std::f64::consts::FRAC_PI_2));
    let reserved = normal.iter().all(|s| s.sample.reserved == 0);
    checks.push(check(
        "flags as specified while served",
        unjustified_safe == 0 && !lockstep && fallen_consistent && reserved,
        format!(
            "SAFE_MODE entries without {} misses before them: {unjustified_safe}; LOCKSTEP {lockstep}; \
             FALLEN matches |alpha| > pi/2 {fallen_consistent}; reserved 0 {reserved}",
            spec.watchdog_periods
        ),
    ));

    // B. The controller goes away.
    let last_answered = checker.seen.last().map(|s| s.sample.seq).unwrap_or(0);
    let entered = checker.serve(Duration::from_millis(500), false, |s| s.has(state_flags::SAFE_MODE))?;
    let first_safe = checker.seen.last().map(|s| s.sample.seq).unwrap_or(0);
    // State k + 1 carries the mode decided at tick k.
    let periods = first_safe.saturating_sub(last_answered + 1);
    checks.push(check(
        "enters safe mode when the controller goes away",
        entered && periods <= spec.watchdog_periods + 1,
        if entered {
            format!("SAFE_MODE {periods} periods after the last answer (watchdog {} periods)", spec.watchdog_periods)
        } else {
            "no SAFE_MODE within 500 ms of silence".to_string()
        },
    ));

    // C. The controller returns.
    checker.controller.reset();
    let back_from = checker.seen.last().map(|s| s.sample.seq).unwrap_or(0);
    let recovered = checker.serve(Duration::from_secs(1), true, |s| !s.has(state_flags::SAFE_MODE))?;
    let resumed_at = checker.seen.last().map(|s| s.sample.seq).unwrap_or(0);
    let periods = resumed_at.saturating_sub(back_from + 1);
    checks.push(check(
        "recovers when the controller returns",
        recovered && periods <= spec.resume_after + RESUME_SLACK_PERIODS,
        if recovered {
            format!("SAFE_MODE cleared {periods} periods after answers resumed (resume after {})", spec.resume_after)
        } else {
            "still in SAFE_MODE 1 s after answers resumed".to_string()
        },
    ));
    checker.serve(Duration::from_millis(300), true, |_| false)?;

    // D. A second state publisher.
    let second = checker.state_service.publisher_builder().create();
    checks.push(check(
        "refuses a second state publisher",
        matches!(second, Err(PublisherCreateError::ExceedsMaxSupportedPublishers)),
        match &second {
            Err(e) => format!("second publisher: {e:?}"),
            Ok(_) => "a second state publisher was created".to_string(),
        },
    ));
    drop(second);

    // E. Clean stop.
    // SAFETY: kill(2) on our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let final_seen = checker.serve(Duration::from_secs(5), true, |s| s.has(state_flags::FINAL))?;
    let status = terminate(&mut child);
    checks.push(check(
        "stops cleanly on SIGTERM (FINAL state, exit 0)",
        final_seen && status.is_some_and(|s| s.success()),
        format!("FINAL seen {final_seen}, exit {}", status.map_or("none (killed)".to_string(), |s| s.to_string())),
    ));
    Ok(checks)
}

/// The table `balbot check-plant` prints.
pub fn render(checks: &[Check]) -> String {
    let mut out = String::new();
    for c in checks {
        out.push_str(&format!("{:<4} {:<62} {}\n", if c.passed { "PASS" } else { "FAIL" }, c.name, c.figure));
    }
    let failed = checks.iter().filter(|c| !c.passed).count();
    out.push_str(&format!("{} passed, {} failed\n", checks.len() - failed, failed));
    out
}
