//! The closed loop against its closed-form solution: with the form-matched
//! torque-free row and η_r(0) = η(0), e_α obeys ë + K_d ė + K_p e = 0.

use balbot_core::control::analytic::tilt_error;
use balbot_files::TrajectoryRow;
use balbot_model::{ControlMode, Scenario};
use balbot_offline::offline::simulate;

fn builtin(name: &str) -> Scenario {
    Scenario::builtin(name).unwrap().unwrap()
}

fn analytic(scenario: &Scenario, t: f64) -> f64 {
    let c = scenario.spec.controller.as_ref().unwrap();
    let r0 = c.reference.unwrap().sample(0.0);
    let s0 = scenario.initial_state();
    tilt_error(c.paper_gains().k_p, c.paper_gains().k_d, s0.alpha() - r0.value, s0.alpha_dot - r0.d1, t)
}

fn row_at(rows: &[TrajectoryRow], t: f64) -> &TrajectoryRow {
    rows.iter().min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs())).unwrap()
}

#[test]
fn continuous_mode_follows_the_analytic_tilt_error_on_both_forms() {
    for name in ["paper-fig2", "paper-fig2-body"] {
        let scenario = builtin(name);
        assert_eq!(scenario.spec.mode, ControlMode::Continuous);
        let rows = simulate(&scenario).unwrap();
        for t in [0.5, 1.0, 2.0, 5.0] {
            let row = row_at(&rows, t);
            assert!((row.t - t).abs() < 1e-12);
            let want = analytic(&scenario, t);
            let got = row.e_alpha.unwrap();
            println!("{name}: e_alpha({t}) = {got:.9e}, analytic {want:.9e}, diff {:.2e}", got - want);
            assert!((got - want).abs() < 1e-6, "{name} t = {t}: {got} vs {want}");
        }
        let max_e_eta = rows.iter().map(|r| r.e_eta1.unwrap().abs().max(r.e_eta2.unwrap().abs())).fold(0.0, f64::max);
        println!("{name}: max |e_eta| = {max_e_eta:.2e}");
        assert!(max_e_eta < 1e-9, "{name}: max |e_eta| {max_e_eta:e}");
    }
}

/// Max |e_α − analytic| over 0..=5 s with the law sampled at `period_s`.
fn sampled_error(name: &str, period_s: f64) -> f64 {
    sampled_error_applied(name, period_s, balbot_model::ApplyMode::SameTick)
}

/// The same, the torque applied as `apply` says.
fn sampled_error_applied(name: &str, period_s: f64, apply: balbot_model::ApplyMode) -> f64 {
    let mut spec = builtin(name).spec;
    spec.mode = ControlMode::Sampled;
    spec.control_period_s = period_s;
    spec.duration_s = 5.0;
    spec.plant.apply = apply;
    let scenario = Scenario::from_spec(spec, name, None).unwrap();
    simulate(&scenario)
        .unwrap()
        .iter()
        .map(|r| (r.e_alpha.unwrap() - analytic(&scenario, r.t)).abs())
        .fold(0.0, f64::max)
}

/// Zero-order hold and Euler-advanced η_r are first order in the period.
#[test]
fn sampled_mode_error_shrinks_linearly_with_the_period() {
    for name in ["paper-fig2", "paper-fig2-body"] {
        let errors: Vec<f64> = [1e-3, 5e-4, 2.5e-4].iter().map(|&p| sampled_error(name, p)).collect();
        println!(
            "{name}: sampled max |e_alpha - analytic| over 5 s: 1 ms {:.3e}, 0.5 ms {:.3e}, 0.25 ms {:.3e}; ratios {:.3}, {:.3}",
            errors[0],
            errors[1],
            errors[2],
            errors[0] / errors[1],
            errors[1] / errors[2]
        );
        assert!(errors[0] > 1e-6, "sampling should show: {errors:?}");
        for w in errors.windows(2) {
            let ratio = w[0] / w[1];
            assert!((1.8..2.2).contains(&ratio), "{name}: ratio {ratio} in {errors:?}");
        }
    }
}

/// The paper's α row on a body-form robot (α_d = π/3, NXTway-GS): stable,
/// upright, but α settles at ≈ 0.732 rad (41.9°), 0.315 rad short. The
/// steady state solves the body's torque-free row with the paper row's
/// demand: s = m_b g l sin α / (2 I_wa + m0 r² + m_b l r cos α) and
/// K_p e_α = (m_b l r cos α · s − m_b g l sin α) / I_p.
#[test]
fn paper_row_on_body_form_is_stable_but_biased() {
    let scenario = builtin("paper-row-on-body");
    let rows = simulate(&scenario).unwrap();
    assert!(rows.iter().all(|r| r.alpha.abs() < std::f64::consts::FRAC_PI_2), "fell over");
    let last = rows.last().unwrap();
    println!(
        "paper row on body form: final alpha {:.4} rad ({:.2} deg), e_alpha {:.4}",
        last.alpha,
        last.alpha.to_degrees(),
        last.e_alpha.unwrap()
    );
    assert!((last.alpha - 0.7318).abs() < 2e-3, "final alpha {}", last.alpha);
    // Settled: the last second barely moves.
    let a_9 = row_at(&rows, 9.0).alpha;
    assert!((last.alpha - a_9).abs() < 1e-4, "not settled: {a_9} → {}", last.alpha);
    // The form-matched row on the same robot has no bias.
    let matched = simulate(&builtin("paper-fig2-body")).unwrap();
    assert!(matched.last().unwrap().e_alpha.unwrap().abs() < 1e-8);
}

/// The same law, sampled, keeps the default scenario's robot upright and
/// tracking within a milliradian.
#[test]
fn default_scenario_tracks_in_sampled_mode() {
    let scenario = builtin("balance-body");
    assert_eq!(scenario.spec.mode, ControlMode::Sampled);
    let rows = simulate(&scenario).unwrap();
    let worst = rows.iter().map(|r| r.e_alpha.unwrap().abs()).fold(0.0, f64::max);
    assert!(worst < 1e-3, "max |e_alpha| {worst}");
}

/// Sampled at `period_s`, torque applied at the next tick (a one-period
/// transport delay, as a fieldbus drive).
fn next_tick_error(name: &str, period_s: f64) -> f64 {
    sampled_error_applied(name, period_s, balbot_model::ApplyMode::NextTick)
}

/// What the one-period delay of `next-tick` costs in tracking at 1 kHz, and
/// that its error is still first order in the period (the delay shrinks
/// with it).
#[test]
fn next_tick_delay_costs_tracking_but_stays_first_order() {
    for name in ["paper-fig2", "paper-fig2-body"] {
        let same = sampled_error(name, 1e-3);
        let delayed: Vec<f64> = [1e-3, 5e-4, 2.5e-4].iter().map(|&p| next_tick_error(name, p)).collect();
        println!(
            "{name}: max |e_alpha - analytic| over 5 s at 1 kHz: same-tick {same:.3e}, next-tick {:.3e} ({:.2}x); \
             next-tick at 2 and 4 kHz {:.3e}, {:.3e}",
            delayed[0],
            delayed[0] / same,
            delayed[1],
            delayed[2]
        );
        assert!(delayed[0] > same, "{name}: a delay cannot track better");
        for w in delayed.windows(2) {
            let ratio = w[0] / w[1];
            assert!((1.8..2.2).contains(&ratio), "{name}: ratio {ratio} in {delayed:?}");
        }
    }
}

/// `[controller.model]`: the controller's own model of the robot. Factors
/// of 1 change nothing, to the bit; a body 20 % heavier than the
/// controller believes breaks the exact cancellation, and the tilt error
/// leaves its closed form — measurably, while the robot still stands.
#[test]
fn a_controller_model_other_than_the_plant_breaks_the_exact_tracking() {
    let text = |model: &str| {
        balbot_model::builtin::scenario_text("paper-fig2-body")
            .unwrap()
            .replace("[controller]", &format!("{model}\n[controller]"))
    };
    let with = |table: &str| {
        let t = text("");
        let t = format!("{t}\n[controller.model]\n{table}\n");
        Scenario::from_toml_str(&t, "mismatch", None).unwrap()
    };
    let exact = builtin("paper-fig2-body");
    let worst = |s: &Scenario| {
        let rows = simulate(s).unwrap();
        rows.iter().map(|r| (r.e_alpha.unwrap() - analytic(s, r.t)).abs()).fold(0.0, f64::max)
    };
    let ones = with("scale = { m_b_kg = 1.0, l_m = 1.0, i_by_kg_m2 = 1.0 }");
    assert_eq!(ones.controller_robot, exact.robot);
    assert_eq!(simulate(&ones).unwrap(), simulate(&exact).unwrap(), "factors of 1 change nothing");
    let heavy = with("scale = { m_b_kg = 1.2 }");
    assert_eq!(heavy.controller_robot.m_b_kg, exact.robot.m_b_kg * 1.2);
    assert_eq!(heavy.robot, exact.robot, "the plant keeps its own robot");
    let (e_exact, e_heavy) = (worst(&exact), worst(&heavy));
    println!("max |e_alpha - closed form|: matched model {e_exact:.3e} rad, body mass +20 % in the controller {e_heavy:.3e} rad");
    assert!(e_exact < 1e-6 && e_heavy > 100.0 * e_exact.max(1e-9), "{e_exact:e} vs {e_heavy:e}");
    let rows = simulate(&heavy).unwrap();
    assert!(rows.iter().all(|r| r.alpha.abs() < 1.5), "the robot still stands");
    let bad = Scenario::from_toml_str(
        &format!("{}\n[controller.model]\nscale = {{ l_m = 0.0 }}\n", text("")),
        "bad.toml",
        None,
    );
    let e = bad.unwrap_err().to_string();
    assert!(e.contains("controller.model.scale.l_m") && e.contains("bad.toml"), "{e}");
}

/// The LQR baseline's law on the full nonlinear simulator: the NXTway-GS
/// (body form, ideal drive, 1 kHz) tipped 0.1 rad comes back upright and to
/// where it started, in either model — its own, and one whose body is 20 %
/// heavier than the real one.
#[test]
fn the_lqr_baseline_balances_the_full_model_from_a_tilt() {
    use balbot_core::control::lqr::{design, LqrLaw, LqrReference};
    use balbot_model::lqr_weights::Weight;
    use balbot_model::{Actuation, LqrWeights, Model, RobotParams, RobotState};
    use balbot_simulator::{Drive, Simulator};
    let weights = LqrWeights {
        q_forward: Weight::Diagonal(vec![1.0, 1e4, 1.0, 1.0]),
        r_forward: 1e3,
        q_yaw: Weight::Diagonal(vec![1.0, 1.0]),
        r_yaw: 1e3,
    };
    let plant = RobotParams::nxtway_gs();
    for (tag, believed) in [("exact", plant), ("body +20 %", RobotParams { m_b_kg: plant.m_b_kg * 1.2, ..plant })] {
        let model = Model::new(believed);
        let law = LqrLaw::new(&design(&model, Actuation::Body, 1e-3, &weights).unwrap(), &model);
        let mut initial = RobotState::default();
        initial.q[5] = 0.1;
        let mut sim = Simulator::new(Model::new(plant), Actuation::Body, Drive::ideal(), initial, 1_000_000, 4);
        let mut max_alpha: f64 = 0.0;
        for _ in 0..10_000 {
            let s = *sim.state();
            max_alpha = max_alpha.max(s.alpha().abs());
            sim.step(&law.torque(&s, &LqrReference::default()));
        }
        let s = sim.state();
        let phi = 0.5 * (s.q[3] + s.q[4]);
        println!(
            "LQR, {tag}: after 10 s alpha {:.2e} rad, mean wheel angle {phi:.2e} rad; max |alpha| {max_alpha:.3}",
            s.alpha()
        );
        assert!(s.alpha().abs() < 1e-3 && phi.abs() < 0.05, "{tag}: {s:?}");
        assert!(max_alpha < 0.2, "{tag}: it never fell (max |alpha| {max_alpha})");
    }
}
