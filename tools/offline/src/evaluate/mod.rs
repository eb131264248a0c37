//! `balbot evaluate`: is the nonlinear law worth it? Both controllers —
//! the paper's law and the LQR baseline — through one matrix of
//! references, robots and model mismatch, offline and in parallel across
//! the cores, each cell the very `balbot sim` run of its scenario; then a
//! report (`report.md`, `cells.csv`, PNG plots) of what each achieved.

pub mod design;
pub mod matrix;
pub mod metrics;
pub mod report;

use crate::offline::simulate_run;
use anyhow::{Context, Result};
use balbot_core::control::analytic::tilt_error;
use balbot_model::{ControllerKind, Scenario};
use indicatif::{ProgressBar, ProgressStyle};
use matrix::{Cell, Mismatch, Reference};
use metrics::Metrics;
use rayon::prelude::*;
use std::time::Instant;

/// Rows kept for a plot: one in this many (a 1 kHz run plotted at 100 Hz).
const PLOT_DECIMATION: usize = 10;

/// One cell's result.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub cell: Cell,
    pub metrics: Metrics,
    /// (t, e_α) of the cells the report plots.
    pub e_alpha: Option<Vec<(f64, f64)>>,
}

/// The paper's Fig. 2 as published (paper form, continuous law) through
/// the evaluation's runner, against the closed form ë + K_d ė + K_p e = 0.
#[derive(Debug, Clone, Copy)]
pub struct Reproduction {
    pub max_deviation_rad: f64,
    pub rows: usize,
    /// The matrix's own lean cell (paper law, NXTway-GS ideal, exact model,
    /// sampled at 1 kHz) against the same closed form, at its plotted rows:
    /// what sampling with a held torque costs.
    pub sampled_max_deviation_rad: Option<f64>,
}

/// max |e − closed form| over `points` (t, e_α) from e(0) = `e0`, ė(0) = 0.
fn deviation(points: impl Iterator<Item = (f64, f64)>, gains: balbot_model::Gains, e0: f64) -> f64 {
    points.map(|(t, e)| (e - tilt_error(gains.k_p, gains.k_d, e0, 0.0, t)).abs()).fold(0.0, f64::max)
}

/// Everything the report says, measured.
#[derive(Debug, Clone)]
pub struct Evaluation {
    pub quick: bool,
    pub outcomes: Vec<Outcome>,
    pub reproduction: Reproduction,
    pub designs: Vec<design::RobotDesign>,
    pub elapsed_s: f64,
    pub threads: usize,
}

/// The cells whose e_α the report draws: each controller, the exact model.
pub fn is_plotted(cell: &Cell) -> bool {
    cell.mismatch == Mismatch::Body(0.0) && is_plotted_reference(&cell.reference)
}

/// The references whose e_α the report draws.
pub fn is_plotted_reference(reference: &Reference) -> bool {
    matches!(reference, Reference::Lean | Reference::Sine | Reference::Push | Reference::Tilt(0.3))
}

/// Run one cell.
pub fn run_cell(cell: &Cell) -> Result<Outcome> {
    let scenario = cell.scenario().with_context(|| format!("building {cell:?}"))?;
    let run = simulate_run(&scenario).with_context(|| format!("running {}", scenario.spec.name))?;
    let metrics = metrics::measure(&run.rows, &scenario.robot, scenario.friction_mu());
    // Up to the fall: after it the rows are a robot on the floor.
    let e_alpha = is_plotted(cell).then(|| {
        run.rows[..metrics.rows].iter().step_by(PLOT_DECIMATION).filter_map(|r| Some((r.t, r.e_alpha?))).collect()
    });
    Ok(Outcome { cell: *cell, metrics, e_alpha })
}

/// The reproduction check: `paper-fig2` as the paper ran it.
pub fn reproduction() -> Result<Reproduction> {
    let scenario = Scenario::builtin("paper-fig2").context("the built-in paper-fig2")??;
    let run = simulate_run(&scenario)?;
    let c = scenario.spec.controller.as_ref().context("paper-fig2 has a controller")?;
    let (gains, reference) = (c.paper_gains(), c.reference.context("paper-fig2 has a reference")?);
    let (s0, r0) = (scenario.initial_state(), reference.sample(0.0));
    anyhow::ensure!(s0.alpha_dot == r0.d1, "paper-fig2 starts at rest");
    let e0 = s0.alpha() - r0.value;
    let max_deviation_rad = deviation(run.rows.iter().filter_map(|r| Some((r.t, r.e_alpha?))), gains, e0);
    Ok(Reproduction { max_deviation_rad, rows: run.rows.len(), sampled_max_deviation_rad: None })
}

/// The whole matrix (`quick`: fewer tilts, mismatches and draws), on
/// `threads` worker threads (0: one per core), with a progress bar.
pub fn evaluate(quick: bool, threads: usize) -> Result<Evaluation> {
    let started = Instant::now();
    let cells = matrix::cells(quick);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().context("starting the worker threads")?;
    let bar = ProgressBar::new(cells.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("evaluate {bar:40} {pos}/{len} cells, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let outcomes: Result<Vec<Outcome>> = pool.install(|| {
        cells
            .par_iter()
            .map(|cell| {
                let out = run_cell(cell);
                bar.inc(1);
                out
            })
            .collect()
    });
    bar.finish_and_clear();
    let outcomes = outcomes?;
    let designs = design::designs()?;
    let mut reproduction = reproduction()?;
    let lean = outcomes.iter().find(|o| {
        let c = &o.cell;
        c.controller == ControllerKind::Paper
            && c.reference == Reference::Lean
            && c.robot == matrix::Robot::NxtIdeal
            && c.mismatch == Mismatch::Body(0.0)
    });
    reproduction.sampled_max_deviation_rad = lean.and_then(|o| {
        let e0 = o.e_alpha.as_ref()?.first()?.1;
        Some(deviation(o.e_alpha.as_ref()?.iter().copied(), balbot_model::Gains::PAPER, e0))
    });
    Ok(Evaluation {
        quick,
        outcomes,
        reproduction,
        designs,
        elapsed_s: started.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
    })
}

impl Evaluation {
    /// The outcome of a cell.
    pub fn get(
        &self,
        controller: ControllerKind,
        reference: Reference,
        robot: matrix::Robot,
        mismatch: Mismatch,
    ) -> Option<&Outcome> {
        self.outcomes.iter().find(|o| {
            let c = &o.cell;
            c.controller == controller && c.reference == reference && c.robot == robot && c.mismatch == mismatch
        })
    }
}
