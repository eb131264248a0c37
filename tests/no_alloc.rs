//! The real loop bodies of both processes allocate nothing per tick.
//!
//! A counting global allocator counts every allocation made while the loops
//! run (all threads). The plant (`PlantLoop::run`, lockstep, real simulator
//! backend) and the controller (`ControllerLoop::run`, real law) exchange
//! samples through iceoryx2 for 1 000 and then 11 000 ticks: balbot's own
//! allocations must not grow with the number of ticks at all.
//!
//! iceoryx2 0.10's `loan_uninit` itself boxes one 48-byte chunk handle per
//! loan (see `balbot_interfaces::alloc_audit`); those are counted apart and
//! pinned at exactly one per published sample, so any further allocation
//! upstream shows up here too.

use balbot_controller::process::{ControllerConfig, ControllerLoop};
use balbot_controller::Controller;
use balbot_interfaces::services::{ServiceNames, WaitMode};
use balbot_interfaces::Scenario;
use balbot_plant::process::{PlantConfig, PlantLoop};
use balbot_plant::{SimBackend, Simulator};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;

struct Counting;

static ARMED: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static UPSTREAM_LOAN_ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

fn count() {
    if ARMED.load(Ordering::Relaxed) {
        if balbot_interfaces::alloc_audit::in_upstream() {
            UPSTREAM_LOAN_ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        } else {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// (balbot's, iceoryx2 loans') allocations while plant and controller ran `ticks` ticks.
fn allocations_during_run(ticks: u64, wait: WaitMode, tag: &str) -> (u64, u64) {
    let scenario = Scenario::builtin("paper-fig3").unwrap().unwrap();
    let names = ServiceNames::new(&format!("noalloc-{tag}-{ticks}-{}", std::process::id())).unwrap();

    let (ready_tx, ready_rx) = mpsc::channel();
    let controller_names = names.clone();
    let controller_scenario = scenario.clone();
    let controller = std::thread::spawn(move || {
        let cfg = ControllerConfig {
            names: controller_names,
            wait,
            spin_guard_frac: 0.0,
            exit_on_final: true,
            state_timeout_periods: 3,
            fall_limit_rad: std::f64::consts::FRAC_PI_2,
        };
        let mut lp = ControllerLoop::new(cfg, Controller::for_scenario(&controller_scenario).unwrap()).unwrap();
        ready_tx.send(()).unwrap();
        let stop = AtomicBool::new(false);
        lp.run(&stop).unwrap();
        lp.stats.torques_published
    });
    ready_rx.recv().unwrap();

    let cfg = PlantConfig {
        names,
        period_ns: scenario.period_ns(),
        ticks,
        deadline_ns: scenario.period_ns() / 2,
        wait,
        lockstep: true,
        spin_margin_ns: 0,
        startup_timeout_ns: 5_000_000_000,
        fall_limit_rad: std::f64::consts::FRAC_PI_2,
        watchdog: Default::default(),
        command_limit_nm: scenario.robot.drive.and_then(|d| d.max_torque_nm),
    };
    let mut plant = PlantLoop::new(cfg, SimBackend::new(Simulator::for_scenario(&scenario))).unwrap();
    let stop = AtomicBool::new(false);

    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let before_upstream = UPSTREAM_LOAN_ALLOCATIONS.load(Ordering::SeqCst);
    ARMED.store(true, Ordering::SeqCst);
    plant.run(&stop).unwrap();
    let answered = controller.join().unwrap();
    ARMED.store(false, Ordering::SeqCst);
    let own = ALLOCATIONS.load(Ordering::SeqCst) - before;
    let upstream = UPSTREAM_LOAN_ALLOCATIONS.load(Ordering::SeqCst) - before_upstream;

    assert_eq!(plant.stats.answered_in_time, ticks + 1, "every tick went through the loop");
    assert_eq!(answered, ticks + 1);
    (own, upstream)
}

#[test]
fn loops_do_not_allocate_per_tick() {
    for (wait, tag) in [(WaitMode::Spin, "spin"), (WaitMode::Event, "event")] {
        // Warm-up: any one-time lazy initialisation happens here.
        allocations_during_run(100, wait, tag);
        let (short, short_loans) = allocations_during_run(1_000, wait, tag);
        let (long, long_loans) = allocations_during_run(11_000, wait, tag);
        println!(
            "{tag}: balbot's allocations while running 1 001 ticks: {short}, 11 001 ticks: {long} \
             (set-up and teardown only); iceoryx2 loan handles: {short_loans}, {long_loans}"
        );
        assert_eq!(long, short, "{tag}: {} allocations per 10 000 extra ticks", long as i64 - short as i64);
        // Two samples per tick (state and torque), one loan each.
        assert_eq!(short_loans, 2 * 1_001, "{tag}: iceoryx2 loan allocations changed");
        assert_eq!(long_loans, 2 * 11_001, "{tag}: iceoryx2 loan allocations changed");
    }
}
