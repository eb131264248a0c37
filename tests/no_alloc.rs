//! The real loop bodies of both processes allocate nothing per tick — in
//! lockstep, and in real time while deadlines are missed, the watchdog
//! enters and leaves safe mode, the plant overruns and skips ticks, and the
//! controller sees an outage.
//!
//! A counting global allocator counts every allocation made on the two loop
//! threads (the plant's `PlantLoop::run`, the controller's
//! `ControllerLoop::step`) from their 100th tick to their end; the record
//! writer threads, which format files and messages, are not loop threads
//! and are not counted. balbot's own allocations there must be zero.
//!
//! iceoryx2 0.10's `loan_uninit` itself boxes one 48-byte chunk handle per
//! loan (see `balbot_runtime::alloc_audit`); those are counted apart and
//! pinned at exactly one per published sample, so any further allocation
//! upstream shows up here too.

use balbot_controller::output::event_sink;
use balbot_controller::process::{ControllerConfig, ControllerLoop, Step};
use balbot_core::control::Controller;
use balbot_core::plant::tick::TickConfig;
use balbot_files::CsvRecorder;
use balbot_hardware::{Applied, Backend, BackendError};
use balbot_model::{ApplyMode, RobotState, Scenario};
use balbot_plant::process::{PlantConfig, PlantLoop};
use balbot_plant::writers::{Recorder, RunInfo};
use balbot_runtime::alloc_audit::{audit, Counting};
use balbot_runtime::WaitMode;
use balbot_simulator::{SimBackend, Simulator};
use balbot_wire::services::ServiceNames;
use nalgebra::Vector2;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::sync::Arc;
use std::time::Duration;

/// Ticks (or served states) after which a loop thread's allocations count.
const WARM_UP: u64 = 100;

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The simulator, with the audit switched on at tick `WARM_UP` (on the
/// plant's loop thread, which calls `read`) and a stall at `stall_at`.
struct Audited {
    inner: SimBackend,
    stall_at: Option<(u64, Duration)>,
    reads_audited: u64,
}

impl Backend for Audited {
    fn name(&self) -> &'static str {
        "audited simulator"
    }
    fn configure(&mut self, period_ns: u64) -> Result<(), BackendError> {
        self.inner.configure(period_ns)
    }
    fn activate(&mut self) -> Result<(), BackendError> {
        self.inner.activate()
    }
    fn read(&mut self, tick: u64) -> Result<RobotState, BackendError> {
        if tick >= WARM_UP {
            audit(true);
            self.reads_audited += 1;
        }
        if let Some((at, how_long)) = self.stall_at {
            if tick >= at {
                // The plant's thread stalls (a page fault storm, a higher
                // priority task): its next wake-up is many periods late.
                std::thread::sleep(how_long);
                self.stall_at = None;
            }
        }
        self.inner.read(tick)
    }
    fn write(&mut self, tau_nm: &Vector2<f64>) -> Result<Applied, BackendError> {
        self.inner.write(tau_nm)
    }
    fn deactivate(&mut self) {
        self.inner.deactivate()
    }
    fn ground_truth(&self) -> Option<RobotState> {
        self.inner.ground_truth()
    }
}

struct Run {
    lockstep: bool,
    ticks: u64,
    wait: WaitMode,
    apply: ApplyMode,
    /// Stall the plant at this tick for this long.
    plant_stall: Option<(u64, Duration)>,
    /// Pause the controller after this many served states for this long.
    controller_pause: Option<(u64, Duration)>,
    /// The scenario (a `[motion]` one runs the outer loops and the estimator).
    scenario: &'static str,
    /// A third thread commands the robot live through the run.
    commander: bool,
}

/// What the audited window of each loop thread saw.
struct Audit {
    plant_own: u64,
    plant_upstream: u64,
    plant_publishes: u64,
    controller_own: u64,
    controller_upstream: u64,
    controller_answers: u64,
    plant: balbot_plant::process::PlantStats,
    controller: balbot_controller::process::ControllerStats,
}

fn audited_run(run: &Run, tag: &str) -> Audit {
    let scenario = Scenario::builtin(run.scenario).unwrap().unwrap();
    let names = ServiceNames::new(&format!("noalloc-{tag}-{}", std::process::id())).unwrap();
    let commanding = Arc::new(AtomicBool::new(run.commander));
    let commander = run.commander.then(|| {
        let (names, on) = (names.clone(), Arc::clone(&commanding));
        std::thread::spawn(move || {
            let ports = balbot_wire::ports::CommanderPorts::open("noalloc-commander", &names).unwrap();
            let mut seq = 0;
            while on.load(Ordering::Relaxed) {
                seq += 1;
                let v = if seq % 200 < 100 { 0.2 } else { -0.2 };
                let cmd = balbot_wire::MotionCommand {
                    seq,
                    publish_time_ns: balbot_wire::clock::monotonic_ns(),
                    mode: balbot_wire::motion_mode::VELOCITY,
                    v_m_s: v,
                    ..Default::default()
                };
                ports.command.send_copy(cmd).unwrap();
                std::thread::sleep(Duration::from_millis(2));
            }
            seq
        })
    });
    let (ready_tx, ready_rx) = mpsc::channel();
    let (controller_names, controller_scenario) = (names.clone(), scenario.clone());
    let (wait, pause) = (run.wait, run.controller_pause);
    let controller = std::thread::spawn(move || {
        let cfg = ControllerConfig {
            pair: balbot_core::pairing::PairRule::Operator,
            names: controller_names,
            wait,
            spin_guard_frac: 0.0,
            exit_on_final: true,
            state_timeout_periods: 10,
            min_outage_ns: 20_000_000,
            fall_limit_rad: std::f64::consts::FRAC_PI_2,
            command_timeout_s: 0.5,
        };
        let law = Controller::for_scenario(&controller_scenario).unwrap().unwrap();
        let mut lp = ControllerLoop::new(cfg, law, event_sink("no-alloc controller").unwrap()).unwrap();
        ready_tx.send(()).unwrap();
        let (mut answered, mut paused) = (0u64, false);
        let mut audited_answers = 0;
        let before = loop {
            if answered == WARM_UP {
                break audit(true);
            }
            if let Step::Served(balbot_controller::process::Served::Answered { .. }) = lp.step().unwrap() {
                answered += 1;
            }
        };
        loop {
            match lp.step().unwrap() {
                Step::Served(balbot_controller::process::Served::Answered { final_state, .. }) => {
                    answered += 1;
                    audited_answers += 1;
                    if final_state {
                        break;
                    }
                }
                Step::Served(_) | Step::Waited => {}
            }
            if let Some((after, how_long)) = pause {
                if answered >= after && !paused {
                    // The controller stalls: the plant misses deadlines and goes safe.
                    std::thread::sleep(how_long);
                    paused = true;
                }
            }
        }
        let after = audit(false);
        lp.account_cpu();
        lp.finish_records();
        (after.0 - before.0, after.1 - before.1, audited_answers, lp.stats)
    });
    ready_rx.recv().unwrap();

    let cfg = PlantConfig {
        names,
        tick: TickConfig {
            period_ns: scenario.period_ns(),
            ticks: Some(run.ticks),
            deadline_ns: scenario.period_ns() / 2,
            apply: run.apply,
            apply_margin_ns: 20_000,
            lockstep: run.lockstep,
            fall_limit_rad: balbot_model::DEFAULT_FALL_LIMIT_RAD,
            watchdog: Default::default(),
            command_limit_nm: scenario.robot.drive.and_then(|d| d.max_torque_nm),
        },
        wait: run.wait,
        spin_margin_ns: 0,
        startup_timeout_ns: 5_000_000_000,
        // The controller is a thread of this process: the first publisher pairs.
        pair: balbot_core::pairing::PairRule::Operator,
    };
    let backend = Audited {
        inner: SimBackend::new(Simulator::for_scenario(&scenario)),
        stall_at: run.plant_stall,
        reads_audited: 0,
    };
    let dir = tempfile::tempdir().unwrap();
    let run_info = RunInfo {
        program: "no-alloc plant",
        scenario: &scenario,
        timeline: balbot_plant::timeline::Header {
            scenario: scenario.spec.name.clone(),
            period_ns: cfg.tick.period_ns,
            tick: cfg.tick,
        },
        per_tick: true,
    };
    let sinks = CsvRecorder.sinks(&run_info, dir.path()).unwrap();
    let mut plant = PlantLoop::new(cfg, backend, sinks).unwrap();
    let stop = AtomicBool::new(false);
    let before = audit(false);
    plant.run(&stop).unwrap();
    let after = audit(false);
    assert!(plant.finish_records().is_none());
    let (controller_own, controller_upstream, controller_answers, controller_stats) = controller.join().unwrap();
    commanding.store(false, Ordering::Relaxed);
    if let Some(c) = commander {
        assert!(c.join().unwrap() > 0);
    }
    Audit {
        plant_own: after.0 - before.0,
        plant_upstream: after.1 - before.1,
        plant_publishes: plant.backend().reads_audited,
        controller_own,
        controller_upstream,
        controller_answers,
        plant: plant.stats.clone(),
        controller: controller_stats,
    }
}

fn assert_no_own_allocations(tag: &str, a: &Audit) {
    println!(
        "{tag}: balbot's allocations on the loop threads after tick {WARM_UP}: plant {}, controller {}; \
         iceoryx2 loan handles: plant {} for {} states, controller {} for {} torques",
        a.plant_own, a.controller_own, a.plant_upstream, a.plant_publishes, a.controller_upstream, a.controller_answers
    );
    assert_eq!(a.plant_own, 0, "{tag}: the plant loop allocated");
    assert_eq!(a.controller_own, 0, "{tag}: the controller loop allocated");
    // One chunk handle per loan, one loan per sample: nothing else upstream.
    assert_eq!(a.plant_upstream, a.plant_publishes, "{tag}: iceoryx2 allocations per state changed");
    assert_eq!(a.controller_upstream, a.controller_answers, "{tag}: iceoryx2 allocations per torque changed");
}

#[test]
fn lockstep_loops_do_not_allocate_per_tick() {
    for (wait, tag) in [(WaitMode::Spin, "spin"), (WaitMode::Event, "event")] {
        let run = Run {
            lockstep: true,
            ticks: 5_000,
            wait,
            apply: ApplyMode::SameTick,
            plant_stall: None,
            controller_pause: None,
            scenario: "paper-fig3",
            commander: false,
        };
        let a = audited_run(&run, tag);
        assert_eq!(a.plant.counters.answered_in_time, 5_001, "every tick went through the loop");
        assert_no_own_allocations(&format!("lockstep {tag}"), &a);
    }
}

/// The outer loops, the command intake with a live commander, the deadman
/// and the plant's raw IMU estimator, in real time at 1 kHz.
#[test]
fn motion_loops_with_a_commander_do_not_allocate_per_tick() {
    let run = Run {
        lockstep: false,
        ticks: 3_000,
        wait: WaitMode::Event,
        apply: ApplyMode::SameTick,
        plant_stall: None,
        controller_pause: None,
        scenario: "hold-position-real",
        commander: true,
    };
    let a = audited_run(&run, "motion");
    println!(
        "motion: {} commands taken, {} rejected",
        a.controller.counters.commands_taken, a.controller.counters.commands_rejected
    );
    assert!(
        a.controller.counters.commands_taken > 100,
        "the commander's commands were taken: {}",
        a.controller.counters.commands_taken
    );
    assert_no_own_allocations("motion with a commander", &a);
}

/// Real time at 1 kHz with the faults a robot meets: the controller stalls
/// (deadline misses, safe mode, resume), the plant stalls (an overrun that
/// skips ticks, an outage on the controller's side), in both apply modes.
#[test]
fn real_time_loops_do_not_allocate_through_misses_safe_mode_overruns_and_outages() {
    for apply in [ApplyMode::SameTick, ApplyMode::NextTick] {
        let run = Run {
            lockstep: false,
            ticks: 3_000,
            wait: WaitMode::Event,
            apply,
            plant_stall: Some((2_000, Duration::from_millis(60))),
            controller_pause: Some((1_000, Duration::from_millis(40))),
            scenario: "paper-fig3",
            commander: false,
        };
        let a = audited_run(&run, apply.name());
        let (p, c) = (&a.plant, &a.controller);
        println!(
            "{}: {} misses, {} safe-mode entries / {} exits, {} overruns skipping {} ticks, {} controller outage(s)",
            apply.name(),
            p.counters.deadline_misses,
            p.counters.safe_mode_entries,
            p.counters.safe_mode_exits,
            p.counters.overruns,
            p.counters.skipped_ticks,
            c.counters.outages
        );
        assert!(
            p.counters.deadline_misses >= 3 && p.counters.safe_mode_entries >= 1 && p.counters.safe_mode_exits >= 1,
            "{p:?}"
        );
        assert!(p.counters.overruns >= 1 && p.counters.skipped_ticks >= 10, "{p:?}");
        assert!(c.counters.outages >= 1, "{c:?}");
        assert_no_own_allocations(apply.name(), &a);
    }
}
