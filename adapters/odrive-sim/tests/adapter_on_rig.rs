//! The adapter's backend on the simulated rig, in one process: the state
//! it reports (wheel angles and speeds through the gear, the encoders'
//! body-relative reading and the body's pitch put back together, the tilt
//! estimated from the IIO IMU) against the simulated robot's true state,
//! and the torque it commands arriving at the wheels with its sign.

mod common;

use balbot_hardware::nalgebra::Vector2;
use balbot_hardware::Backend;
use balbot_model::state::q_index;
use balbot_model::Scenario;
use balbot_wire::clock::monotonic_ns;

#[test]
fn the_adapter_reports_the_simulated_robots_state_and_drives_its_wheels() {
    let scenario = Scenario::load("hold-position-real").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let common::OnRig { rig, mut backend, .. } = common::on_rig(&scenario, dir.path());
    // A torque the robot falls under (no controller): its state moves fast
    // enough that a wrong sign or scale shows within 60 ticks.
    let tau = Vector2::new(0.02, 0.01);
    let mut worst = [0.0f64; 4];
    for tick in 0..60 {
        let start = monotonic_ns();
        let s = backend.read(tick).unwrap();
        let truth = *rig.borrow().state();
        if tick > 5 {
            worst[0] = worst[0].max((s.q[q_index::ALPHA] - truth.q[q_index::ALPHA]).abs());
            worst[1] = worst[1].max((s.q[q_index::PHI1] - truth.q[q_index::PHI1]).abs());
            worst[2] = worst[2].max((s.eta[1] - truth.eta[1]).abs());
            worst[3] = worst[3].max((s.q[q_index::THETA] - truth.q[q_index::THETA]).abs());
        }
        if tick % 20 == 0 {
            println!(
                "tick {tick}: adapter α {:+.4} φ1 {:+.4} η {:+.3} {:+.3}; true α {:+.4} φ1 {:+.4} η {:+.3} {:+.3}",
                s.q[5], s.q[3], s.eta[0], s.eta[1], truth.q[5], truth.q[3], truth.eta[0], truth.eta[1]
            );
        }
        backend.write(&tau).unwrap();
        while monotonic_ns() < start + scenario.period_ns() {
            std::thread::sleep(std::time::Duration::from_micros(50));
        }
    }
    let axes = rig.borrow().axes().clone();
    println!("worst |Δα| {:.4}, |Δφ1| {:.4}, |Δη2| {:.4}, |Δθ| {:.4}", worst[0], worst[1], worst[2], worst[3]);
    assert_eq!((axes[0].torque_nm(), axes[1].torque_nm()), (0.02, -0.01), "wheel torques through the directions");
    // In this fall from rest the estimate trails by 20 mrad at worst (30 when
    // the filter took a ground distance formed from its last pitch, and held
    // the gyro over each period); a wrong sign or scale is ~0.1 rad off.
    assert!(worst[0] < 0.03, "the tilt estimate follows the true α: {worst:?}");
    assert!(worst[1] < 0.03 && worst[2] < 0.5, "wheel angles and speeds: {worst:?}");
    assert!(worst[3] < 0.01, "heading by odometry: {worst:?}");
    assert_eq!(backend.drive_status(), 0, "{:?}", backend.fault());
}
