//! The offline simulator behind `balbot sim`: plant and law in one process,
//! faster than real time.
//!
//! *Sampled* mode is exactly what the two processes do, because it runs
//! their tick cores (`PlantTick`, `ControllerTick`) over the simulator
//! backend, in lockstep on a virtual clock: the law once per control
//! period, zero-order hold, the plant's screening, clamping and watchdog,
//! the controller's screening (with `plant.apply = "next-tick"` the torque
//! computed from state k is applied at tick k + 1). *Continuous* mode evaluates the law at every integrator stage and
//! integrates η_r with the state, as the paper's Simulink model ran.

use balbot_core::control::counters::ControllerCounters;
use balbot_core::control::tick::{ControllerRules, ControllerTick};
use balbot_core::control::{Controller, Law, LawOutput};
use balbot_core::plant::counters::PlantCounters;
use balbot_core::plant::log::TickRecord;
use balbot_core::plant::tick::{Output, PlantTick, TickConfig};
use balbot_core::plant::trace::ControlTrace;
use balbot_files::TrajectoryRow;
use balbot_hardware::Backend;
use balbot_model::scenario::OpenLoopSpec;
use balbot_model::state::STATE_DIM;
use balbot_model::{ControlMode, Model, RobotState, Scenario};
use balbot_simulator::integrator::rk4_span;
use balbot_simulator::{Drive, SimBackend, Simulator};
use balbot_wire::{StateSample, TorqueCommand};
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

#[derive(Debug, thiserror::Error)]
pub enum OfflineError {
    #[error("{0}: duration 0 runs until stopped, which only the two processes can (`balbot run`); give a duration")]
    Unbounded(String),
    #[error("{0}: {1}")]
    Design(String, balbot_core::control::lqr::LqrError),
}

/// A whole offline run: its rows and both sides' counters.
#[derive(Debug, Clone)]
pub struct SimRun {
    pub rows: Vec<TrajectoryRow>,
    pub plant: PlantCounters,
    /// None for an open-loop scenario.
    pub controller: Option<ControllerCounters>,
}

/// Run a scenario; one row per control period, t = 0 to the duration inclusive.
pub fn simulate(scenario: &Scenario) -> Result<Vec<TrajectoryRow>, OfflineError> {
    Ok(simulate_run(scenario)?.rows)
}

/// Run a scenario, with the counters of both sides.
pub fn simulate_run(scenario: &Scenario) -> Result<SimRun, OfflineError> {
    let ticks = scenario.ticks().ok_or_else(|| OfflineError::Unbounded(scenario.origin.clone()))?;
    Ok(match scenario.spec.mode {
        ControlMode::Sampled => sampled(scenario)?,
        ControlMode::Continuous => {
            SimRun { rows: continuous(scenario, ticks), plant: PlantCounters::default(), controller: None }
        }
    })
}

/// Who answers the plant's states in memory.
enum Answerer {
    Law(Box<ControllerTick>),
    OpenLoop(OpenLoopSpec),
}

impl Answerer {
    fn answer(&mut self, now_ns: u64, sample: &StateSample) -> Option<TorqueCommand> {
        let command = match self {
            Answerer::Law(c) => c.on_state(now_ns, 0, sample)?.command,
            Answerer::OpenLoop(ol) => TorqueCommand {
                seq: sample.seq,
                tau_nm: ol.torque_nm(sample.plant_time_s()).into(),
                receive_time_ns: now_ns,
                ..TorqueCommand::default()
            },
        };
        Some(TorqueCommand { publish_time_ns: now_ns, ..command })
    }
}

/// The two processes' tick cores in one, in lockstep on a virtual clock
/// (each tick at its scheduled time, every answer at once), over the
/// simulator backend the plant process runs: the same rules, the same
/// drives, the same rows.
fn sampled(scenario: &Scenario) -> Result<SimRun, OfflineError> {
    let controller =
        Controller::for_scenario(scenario).map_err(|e| OfflineError::Design(scenario.origin.clone(), e))?;
    let mut backend = SimBackend::new(Simulator::for_scenario(scenario));
    let _ = backend.activate();
    let model = Model::new(scenario.robot);
    let form = scenario.actuation();
    let mut plant = PlantTick::new(TickConfig::for_scenario(scenario, true));
    let mut answerer = match (controller, &scenario.spec.open_loop) {
        (Some(c), _) => Answerer::Law(Box::new(ControllerTick::new(ControllerRules::DEFAULT, c))),
        (None, Some(ol)) => Answerer::OpenLoop(ol.clone()),
        // Validation gives every scenario a controller or an open loop.
        (None, None) => {
            let zero = balbot_model::Waveform::Constant { value: 0.0 };
            Answerer::OpenLoop(OpenLoopSpec { tau1: zero, tau2: zero })
        }
    };
    // An open loop has no law to trace.
    let traced = matches!(answerer, Answerer::Law(_));
    let push = scenario.spec.push;
    let mut rows = Vec::with_capacity(scenario.ticks().unwrap_or(0) as usize + 1);
    let mut keep = |plant: &mut PlantTick| {
        plant.drain(|o| {
            if let Output::Row(r) = o {
                let r = TickRecord { trace: r.trace.filter(|_| traced), ..r };
                rows.push(balbot_files::trajectory::row(&r, &model, form, push));
            }
        })
    };
    plant.start(0);
    while !plant.is_done() {
        let now = plant.next_tick_ns();
        let tick = plant.tick_due(now, false);
        // Simulator reads and writes are infallible.
        let measured = backend.read(tick.seq).unwrap_or_default();
        let truth = backend.ground_truth().unwrap_or(measured);
        let header = plant.state_read(&measured, &truth);
        let sample = header.sample(&measured, now, 0);
        plant.published(now);
        if let Some(answer) = answerer.answer(now, &sample) {
            plant.on_torque(now, &answer);
        }
        let decision = plant.decide(now);
        let applied = backend.write(&decision.command_nm).unwrap_or_default();
        plant.applied(&applied);
        keep(&mut plant);
    }
    plant.finish(plant.next_tick_ns());
    keep(&mut plant);
    plant.close();
    let controller = match answerer {
        Answerer::Law(c) => Some(c.counters().clone()),
        Answerer::OpenLoop(_) => None,
    };
    Ok(SimRun { rows, plant: plant.counters().clone(), controller })
}

fn split(y: &SVector<f64, AUGMENTED_DIM>) -> (RobotState, Vector2<f64>) {
    let state = RobotState::from_vector(&y.fixed_rows::<STATE_DIM>(0).into_owned());
    (state, Vector2::new(y[STATE_DIM], y[STATE_DIM + 1]))
}

fn continuous(scenario: &Scenario, ticks: u64) -> Vec<TrajectoryRow> {
    let spec = scenario.spec.controller.as_ref().expect("validated: continuous scenarios have a controller");
    let model = Model::new(scenario.robot);
    let form = scenario.actuation();
    let law = Law::new(Model::new(scenario.controller_robot), form, scenario.row_form(), spec.paper_gains());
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
        rows.push(TrajectoryRow::new(&model, form, t, &state, &tau, 0.0, Some(trace(&out))));
        if k < ticks {
            y = rk4_span(&mut f, t, &y, period, scenario.spec.substeps);
        }
    }
    rows
}
