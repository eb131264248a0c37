//! The offline simulator behind `balbot sim`: plant and law in one process,
//! faster than real time.
//!
//! *Sampled* mode is exactly what the two processes do (the law once per
//! control period, zero-order hold; with `plant.apply = "next-tick"` the
//! torque computed from state k is applied at tick k + 1, as the plant then
//! does). *Continuous* mode evaluates the law at every integrator stage and
//! integrates η_r with the state, as the paper's Simulink model ran.

use balbot_controller::{Controller, Law, LawOutput};
use balbot_model::state::STATE_DIM;
use balbot_model::{ApplyMode, ControlMode, Model, RobotState, Scenario};
use balbot_plant::integrator::rk4_span;
use balbot_plant::{ControlTrace, Drive, MotionTrace, Simulator, TrajectoryRow};
use nalgebra::{SVector, Vector2};

/// Robot state plus η_r, integrated together in continuous mode.
const AUGMENTED_DIM: usize = STATE_DIM + 2;

pub fn trace(out: &LawOutput) -> ControlTrace {
    ControlTrace {
        alpha_d_rad: out.alpha_d_rad,
        e_alpha_rad: out.e_alpha_rad,
        e_eta_rad_s: [out.e_eta_rad_s[0], out.e_eta_rad_s[1]],
        motion: None,
    }
}

/// The trace of a sampled controller's step: the law's, and the outer
/// loops' reference when they run (what the torque command carries).
fn step_trace(c: &Controller, out: &LawOutput) -> ControlTrace {
    let zero = !matches!(out.status, balbot_controller::LawStatus::Ok);
    ControlTrace {
        motion: c.motion_output().filter(|_| !zero).map(|m| MotionTrace {
            x_ref_m: m.reference.x_m,
            y_ref_m: m.reference.y_m,
            theta_ref_rad: m.reference.theta_rad,
            v_ref_m_s: m.reference.v_m_s,
            omega_ref_rad_s: m.reference.omega_rad_s,
            capped_commands: m.capped_commands,
        }),
        ..trace(out)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    #[error("{0}: duration 0 runs until stopped, which only the two processes can (`balbot run`); give a duration")]
    Unbounded(String),
}

/// Run a scenario; one row per control period, t = 0 to the duration inclusive.
pub fn simulate(scenario: &Scenario) -> Result<Vec<TrajectoryRow>, OfflineError> {
    let ticks = scenario.ticks().ok_or_else(|| OfflineError::Unbounded(scenario.origin.clone()))?;
    Ok(match scenario.spec.mode {
        ControlMode::Sampled => sampled(scenario, ticks),
        ControlMode::Continuous => continuous(scenario, ticks),
    })
}

fn sampled(scenario: &Scenario, ticks: u64) -> Vec<TrajectoryRow> {
    let mut sim = Simulator::for_scenario(scenario);
    let mut controller = Controller::for_scenario(scenario);
    let open_loop = scenario.spec.open_loop.clone();
    // next-tick: the torque computed from the previous state (none before the first).
    let mut pending = Vector2::zeros();
    let mut rows = Vec::with_capacity(ticks as usize + 1);
    for k in 0..=ticks {
        let t = sim.t_s();
        let truth = *sim.state();
        // The controller sees what the sensors report; the record keeps the truth.
        let measured = sim.measure();
        let (computed, trace) = match (&mut controller, &open_loop) {
            (Some(c), _) => {
                let out = c.step(&measured, t);
                (out.tau_nm, Some(step_trace(c, &out)))
            }
            (None, Some(ol)) => (ol.torque_nm(t), None),
            (None, None) => (Vector2::zeros(), None),
        };
        let command = match scenario.apply() {
            ApplyMode::SameTick => computed,
            ApplyMode::NextTick => core::mem::replace(&mut pending, computed),
        };
        let applied = if k < ticks { sim.step(&command) } else { sim.preview(&command) };
        let row = TrajectoryRow::new(sim.model(), sim.form(), t, &truth, &applied.tau_nm, trace);
        rows.push(row.with_alpha_est(measured.alpha()));
    }
    rows
}

fn split(y: &SVector<f64, AUGMENTED_DIM>) -> (RobotState, Vector2<f64>) {
    let state = RobotState::from_vector(&y.fixed_rows::<STATE_DIM>(0).into_owned());
    (state, Vector2::new(y[STATE_DIM], y[STATE_DIM + 1]))
}

fn continuous(scenario: &Scenario, ticks: u64) -> Vec<TrajectoryRow> {
    let spec = scenario.spec.controller.as_ref().expect("validated: continuous scenarios have a controller");
    let model = Model::new(scenario.robot);
    let form = scenario.actuation();
    let law = Law::new(model, form, scenario.row_form(), spec.gains);
    let reference = spec.reference.expect("validated: continuous scenarios have a reference");
    let drive = Drive::for_scenario(scenario);
    let period = scenario.spec.control_period_s;

    let initial = scenario.initial_state();
    let mut y = SVector::<f64, AUGMENTED_DIM>::zeros();
    y.fixed_rows_mut::<STATE_DIM>(0).copy_from(&initial.to_vector());
    // η_r(0) = η(0).
    y[STATE_DIM] = initial.eta[0];
    y[STATE_DIM + 1] = initial.eta[1];

    let mut f = |t: f64, y: &SVector<f64, AUGMENTED_DIM>| {
        let (state, eta_r) = split(y);
        let out = law.evaluate(&state, &eta_r, &reference.sample(t));
        let tau = drive.limit(&state, &out.tau_nm).tau_nm;
        let mut dy = SVector::<f64, AUGMENTED_DIM>::zeros();
        dy.fixed_rows_mut::<STATE_DIM>(0).copy_from(&model.state_derivative(form, &state, &tau));
        dy[STATE_DIM] = out.eta_r_dot[0];
        dy[STATE_DIM + 1] = out.eta_r_dot[1];
        dy
    };

    let mut rows = Vec::with_capacity(ticks as usize + 1);
    for k in 0..=ticks {
        let t = k as f64 * period;
        let (state, eta_r) = split(&y);
        let out = law.evaluate(&state, &eta_r, &reference.sample(t));
        let tau = drive.limit(&state, &out.tau_nm).tau_nm;
        rows.push(TrajectoryRow::new(&model, form, t, &state, &tau, Some(trace(&out))));
        if k < ticks {
            y = rk4_span(&mut f, t, &y, period, scenario.spec.substeps);
        }
    }
    rows
}
