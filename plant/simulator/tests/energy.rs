//! Open loop, no torque: the simulator must conserve the total energy of the
//! nonholonomic model (the constraints do no work). Both robots, both forms
//! (identical without torque), tilted and turning, 10 s at a 1 ms period.

use balbot_model::scenario::DEFAULT_SUBSTEPS;
use balbot_model::{Actuation, Model, RobotParams, RobotState};
use balbot_simulator::{Drive, Simulator};
use nalgebra::{Vector2, Vector6};

/// The scenarios' default sub-steps per period keep the drift below 1e-8 on
/// both robots (the NXTway-GS, swinging through full turns, is the stiffest).
const SUBSTEPS: u32 = DEFAULT_SUBSTEPS;

/// Max relative energy drift, and the largest |α| reached (the body falls).
fn drift(params: RobotParams, form: Actuation, substeps: u32) -> (f64, f64) {
    let model = Model::new(params);
    let initial =
        RobotState { q: Vector6::new(0.0, 0.0, 0.2, 0.0, 0.0, 0.4), eta: Vector2::new(6.0, -2.0), alpha_dot: 0.5 };
    let mut sim = Simulator::new(model, form, Drive::ideal(), initial, 1_000_000, substeps);
    let e0 = model.energy(&initial);
    let (mut worst, mut swing): (f64, f64) = (0.0, 0.0);
    for _ in 0..10_000 {
        sim.step(&Vector2::zeros());
        worst = worst.max((model.energy(sim.state()) - e0).abs() / e0.abs());
        swing = swing.max(sim.state().alpha().abs());
    }
    (worst, swing)
}

#[test]
fn energy_is_conserved_without_torque() {
    for (name, params) in [("nxtway-gs", RobotParams::nxtway_gs()), ("cyberpod", RobotParams::cyberpod())] {
        for form in [Actuation::Paper, Actuation::Body] {
            let (d, swing) = drift(params, form, SUBSTEPS);
            println!(
                "{name} {form:?}: max relative energy drift over 10 s = {d:.3e} \
                 ({SUBSTEPS} RK4 sub-steps per 1 ms), max |alpha| {swing:.2} rad"
            );
            assert!(d < 1e-8, "{name} {form:?}: drift {d:e}");
            assert!(swing > std::f64::consts::PI, "{name}: the body should fall through, max |alpha| {swing}");
        }
    }
}

/// The bound is not met trivially: one sub-step per period drifts visibly, and
/// the drift falls with the step as RK4's should.
#[test]
fn drift_shrinks_with_the_step() {
    let coarse = drift(RobotParams::nxtway_gs(), Actuation::Body, 1).0;
    let fine = drift(RobotParams::nxtway_gs(), Actuation::Body, 2).0;
    println!("drift 1 sub-step {coarse:.3e}, 2 sub-steps {fine:.3e}, ratio {:.1}", coarse / fine);
    assert!(coarse > 1e-8, "coarse drift {coarse:e}");
    assert!(coarse / fine > 8.0, "ratio {}", coarse / fine);
}
