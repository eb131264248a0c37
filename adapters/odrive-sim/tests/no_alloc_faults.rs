//! The adapter's tick allocates nothing, through its faults too: the
//! backend on the simulated rig, a counting allocator counting every
//! allocation of the loop's thread from tick 100 on, outside the rig's own
//! work (`common::sim`, counted apart as not the adapter's); at tick 150 a fault — an axis error, the IMU
//! reading garbage, the dongle unplugged — and 150 ticks in fault after
//! it. The fault is told (by the reporter thread, not counted) with its
//! cause, and the adapter's own allocations stay zero.

mod common;

use balbot_hardware::nalgebra::Vector2;
use balbot_hardware::Backend;
use balbot_model::Scenario;
use balbot_runtime::alloc_audit::{audit, Counting};
use balbot_wire::drive_status;

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[derive(Debug, Clone, Copy)]
enum Fault {
    AxisError,
    ImuGarbage,
    Unplugged,
}

/// Ticks of one case, and the tick its fault comes at.
const TICKS: u64 = 300;
const FAULT_AT: u64 = 150;
const WARM_UP: u64 = 100;

fn run(fault: Fault) -> (u64, String, u32) {
    let scenario = Scenario::load("hold-position-real").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let common::OnRig { rig, imu, unplugged, imu_stopped, mut backend } = common::on_rig(&scenario, dir.path());
    let zero = Vector2::zeros();
    let mut counted_before = 0;
    for tick in 0..TICKS {
        let start = balbot_wire::clock::monotonic_ns();
        if tick == WARM_UP {
            counted_before = audit(true).0;
        }
        if tick == FAULT_AT {
            common::sim(|| match fault {
                Fault::AxisError => rig.borrow_mut().inject_axis_error(0),
                Fault::ImuGarbage => {
                    imu_stopped.set(true);
                    std::fs::write(imu.dir().join("in_anglvel_y_raw"), "garbage\n").unwrap()
                }
                Fault::Unplugged => unplugged.set(true),
            });
        }
        let _ = backend.read(tick);
        let _ = backend.write(&zero);
        // The rig's clock: one period a tick (sleeping is the rig's work).
        common::sim(|| {
            while balbot_wire::clock::monotonic_ns() < start + scenario.period_ns() {
                std::thread::sleep(std::time::Duration::from_micros(50));
            }
        });
    }
    let own = audit(false).0 - counted_before;
    let said = backend.fault().map(|f| f.cause.to_string()).unwrap_or_default();
    let status = backend.drive_status();
    backend.deactivate();
    (own, said, status)
}

#[test]
fn a_tick_allocates_nothing_through_an_axis_error_an_imu_failure_and_a_lost_dongle() {
    for (fault, expected) in [
        (Fault::AxisError, "ODrive node 0 reports axis error"),
        (Fault::ImuGarbage, "`garbage` is not a number"),
        (Fault::Unplugged, "rig: the device is gone"),
    ] {
        let (own, said, status) = run(fault);
        println!("{fault:?}: {own} allocations by the adapter in ticks {WARM_UP}..{TICKS}; fault: {said}");
        assert!(said.contains(expected), "{fault:?}: the fault names its cause `{expected}`: {said}");
        assert_ne!(status & drive_status::FAULT, 0, "{fault:?}: drive_status says FAULT");
        assert_eq!(own, 0, "{fault:?}: the adapter allocated on its tick");
    }
}
