//! A push on the body: its edges fall where the scenario says, not at an
//! integrator stage, and the contact forces a row reports include it.

use balbot_files::TrajectoryRow;
use balbot_model::{Actuation, Model, Push, RobotParams, RobotState};
use balbot_simulator::{Drive, Simulator};
use nalgebra::Vector2;

/// Edges at 10.42 ms and 20.55 ms: inside 1 ms periods and off their
/// 250 µs RK4 stages.
const PUSH: Push = Push { at_s: 0.010_42, duration_s: 0.010_13, force_n: 1.0 };

fn run(period_ns: u64, substeps: u32, until_s: f64) -> RobotState {
    let model = Model::new(RobotParams::nxtway_gs());
    let initial = RobotState { alpha_dot: 0.2, ..RobotState::default() };
    let mut sim =
        Simulator::new(model, Actuation::Body, Drive::ideal(), initial, period_ns, substeps).with_push(Some(PUSH));
    while sim.t_s() < until_s - 1e-12 {
        sim.advance(&Vector2::new(0.01, 0.01));
    }
    *sim.state()
}

#[test]
fn push_edges_inside_a_period_match_a_run_whose_periods_end_at_the_edges() {
    let coarse = run(1_000_000, 4, 0.03);
    // 10 µs periods: both edges are period boundaries.
    let reference = run(10_000, 1, 0.03);
    let diff = (coarse.to_vector() - reference.to_vector()).amax();
    println!("1 ms periods with split edges vs 10 µs periods on the edges: max |Δq, Δν| = {diff:.3e}");
    assert!(diff < 1e-9, "{diff:e}");
    // Without the push the same comparison is as close: the split is exact.
    let v = (run(1_000_000, 4, 0.01).to_vector() - run(10_000, 1, 0.01).to_vector()).amax();
    assert!(v < 1e-9, "{v:e}");
}

#[test]
fn the_contact_forces_of_a_row_include_the_push() {
    let model = Model::new(RobotParams::nxtway_gs());
    let p = &model.params;
    let state =
        RobotState { alpha_dot: 0.3, q: nalgebra::SVector::from([0.0, 0.0, 0.0, 0.0, 0.0, 0.1]), ..Default::default() };
    let tau = Vector2::new(0.02, 0.02);
    let force = PUSH.force_n;
    let row = TrajectoryRow::new(&model, Actuation::Body, 0.0, &state, &tau, force, None);
    let unpushed = TrajectoryRow::new(&model, Actuation::Body, 0.0, &state, &tau, 0.0, None);
    // Newton on the whole robot, along the heading: the ground's traction
    // and the push accelerate the centre of mass.
    let a = model.accel_pushed(Actuation::Body, &state, &tau, force);
    let v_dot = model.forward_speed(&a.eta_dot);
    let (s, c) = state.alpha().sin_cos();
    let m_b_l = p.m_b_kg * p.l_m;
    let momentum_rate = model.m0_kg * v_dot + m_b_l * (a.alpha_ddot * c - state.alpha_dot.powi(2) * s);
    let external = row.traction1 + row.traction2 + force;
    println!("d/dt momentum {momentum_rate:.6e} N vs traction + push {external:.6e} N");
    assert!((momentum_rate - external).abs() < 1e-12, "{momentum_rate} vs {external}");
    assert!((row.traction1 - unpushed.traction1).abs() > 1e-3, "the push changes the traction");
}
