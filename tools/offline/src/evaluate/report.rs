//! The evaluation's report: `report.md` (verdict, region of attraction,
//! success versus mismatch, the exact-model results side by side, the LQR
//! designs, the reproduction check), `cells.csv` (every cell's figures),
//! and the PNG plots. Every number in it is computed from the outcomes.

use super::matrix::{Mismatch, Reference, Robot, QUICK_TILTS_RAD, TILTS_RAD};
use super::{design::RobotDesign, Evaluation, Outcome};
use crate::plot::{line_panels, Panel};
use anyhow::{Context, Result};
use balbot_model::ControllerKind;
use nalgebra::Complex;
use std::fmt::Write as _;
use std::path::Path;

pub const REPORT_MD: &str = "report.md";
pub const CELLS_CSV: &str = "cells.csv";
pub const SUCCESS_PNG: &str = "success-vs-mismatch.png";

const EXACT: Mismatch = Mismatch::Body(0.0);

fn label(c: ControllerKind) -> &'static str {
    match c {
        ControllerKind::Paper => "paper",
        ControllerKind::Lqr => "LQR",
    }
}

/// The file name of a reference's e_α plot.
pub fn e_alpha_png(reference: &Reference) -> String {
    format!("e_alpha-{}.png", reference.name().replace([' ', '/', '.'], "-"))
}

/// One line of `cells.csv`.
#[derive(serde::Serialize)]
struct CellRow {
    controller: &'static str,
    reference: String,
    robot: &'static str,
    mismatch: String,
    success: bool,
    fell: bool,
    time_to_fall_s: Option<f64>,
    within_drive_limits: bool,
    within_friction: bool,
    rms_e_alpha_rad: f64,
    max_e_alpha_rad: f64,
    final_e_alpha_rad: f64,
    max_alpha_rad: f64,
    peak_tau_nm: f64,
    peak_wheel_speed_rad_s: f64,
    drive_energy_j: f64,
    max_position_error_m: Option<f64>,
    rows: usize,
}

impl Evaluation {
    fn tilts(&self) -> &'static [f64] {
        if self.quick {
            &QUICK_TILTS_RAD
        } else {
            &TILTS_RAD
        }
    }

    fn mismatches(&self) -> Vec<Mismatch> {
        Mismatch::all(self.quick)
    }

    fn references(&self) -> Vec<Reference> {
        Reference::all(self.quick)
    }

    fn exact(&self, c: ControllerKind, r: Reference, robot: Robot) -> Option<&Outcome> {
        self.get(c, r, robot, EXACT)
    }

    /// The largest tilt recovered with every smaller one recovered too
    /// (exact model); None when the smallest already failed.
    pub fn region_of_attraction(&self, c: ControllerKind, robot: Robot) -> Option<f64> {
        let mut best = None;
        for &a in self.tilts() {
            match self.exact(c, Reference::Tilt(a), robot) {
                Some(o) if o.metrics.success => best = Some(a),
                _ => break,
            }
        }
        best
    }

    /// The matrix's body mismatch levels |s| > 0, smallest first.
    fn body_levels(&self) -> Vec<f64> {
        let mut levels: Vec<f64> = self
            .mismatches()
            .iter()
            .filter_map(|m| match m {
                Mismatch::Body(s) if *s != 0.0 => Some(s.abs()),
                _ => None,
            })
            .collect();
        levels.sort_by(f64::total_cmp);
        levels.dedup();
        levels
    }

    /// The largest body mismatch s (of the matrix's) such that at every
    /// ±x ≤ s each reference the exact model brings through still succeeds;
    /// Some(0) when even the smallest breaks one, None without body cells.
    pub fn tolerated_mismatch(&self, c: ControllerKind, robot: Robot) -> Option<f64> {
        let holds = |m: Mismatch| {
            self.references().into_iter().all(|r| {
                let exact = self.exact(c, r, robot).is_some_and(|o| o.metrics.success);
                !exact || self.get(c, r, robot, m).is_some_and(|o| o.metrics.success)
            })
        };
        let mut best = Some(0.0);
        for s in self.body_levels() {
            if holds(Mismatch::Body(s)) && holds(Mismatch::Body(-s)) {
                best = Some(s);
            } else {
                break;
            }
        }
        best
    }

    /// (successes, runs) of `c` on `robot` over the cells `keep` selects.
    pub fn successes(
        &self,
        c: ControllerKind,
        robot: Option<Robot>,
        keep: impl Fn(&Mismatch) -> bool,
    ) -> (usize, usize) {
        let runs: Vec<&Outcome> = self
            .outcomes
            .iter()
            .filter(|o| o.cell.controller == c && robot.is_none_or(|r| o.cell.robot == r) && keep(&o.cell.mismatch))
            .collect();
        (runs.iter().filter(|o| o.metrics.success).count(), runs.len())
    }
}

/// Write the report, the cells and the plots into `out`; returns the files.
pub fn write(out: &Path, ev: &Evaluation) -> Result<Vec<String>> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let mut files = vec![REPORT_MD.to_string(), CELLS_CSV.to_string()];
    write_cells(&out.join(CELLS_CSV), ev)?;
    files.extend(plots(out, ev)?);
    std::fs::write(out.join(REPORT_MD), markdown(ev, &files)).with_context(|| format!("writing {REPORT_MD}"))?;
    Ok(files)
}

fn write_cells(path: &Path, ev: &Evaluation) -> Result<()> {
    let mut w = csv::Writer::from_path(path).with_context(|| format!("creating {}", path.display()))?;
    for o in &ev.outcomes {
        let m = &o.metrics;
        w.serialize(CellRow {
            controller: o.cell.controller.name(),
            reference: o.cell.reference.name(),
            robot: o.cell.robot.name(),
            mismatch: o.cell.mismatch.name(),
            success: m.success,
            fell: m.fell,
            time_to_fall_s: m.time_to_fall_s,
            within_drive_limits: m.within_drive_limits,
            within_friction: m.within_friction,
            rms_e_alpha_rad: m.rms_e_alpha_rad,
            max_e_alpha_rad: m.max_e_alpha_rad,
            final_e_alpha_rad: m.final_e_alpha_rad,
            max_alpha_rad: m.max_alpha_rad,
            peak_tau_nm: m.peak_tau_nm,
            peak_wheel_speed_rad_s: m.peak_wheel_speed_rad_s,
            drive_energy_j: m.drive_energy_j,
            max_position_error_m: m.max_position_error_m,
            rows: m.rows,
        })?;
    }
    w.flush()?;
    Ok(())
}

fn plots(out: &Path, ev: &Evaluation) -> Result<Vec<String>> {
    let mut files = Vec::new();
    for reference in ev.references().into_iter().filter(super::is_plotted_reference) {
        files.push(e_alpha_plot(out, ev, reference)?);
    }
    files.push(success_plot(out, ev)?);
    Ok(files)
}

/// e_α of both controllers on the same axes, one panel per robot.
fn e_alpha_plot(out: &Path, ev: &Evaluation, reference: Reference) -> Result<String> {
    let panels: Vec<Panel> = Robot::ALL
        .iter()
        .map(|&robot| Panel {
            title: robot.name().to_string(),
            lines: ControllerKind::ALL
                .iter()
                .filter_map(|&c| Some((label(c), ev.exact(c, reference, robot)?.e_alpha.as_deref()?)))
                .collect(),
            y_range: None,
        })
        .collect();
    let file = e_alpha_png(&reference);
    let title = format!("e_alpha(t), {} — paper law vs LQR, exact model", reference.name());
    line_panels(&out.join(&file), &title, "t [s]", "e_alpha [rad]", &panels)?;
    Ok(file)
}

/// A controller's success rate at each body mismatch [%].
type Curve = (&'static str, Vec<(f64, f64)>);

/// Success rate against the body mismatch, per robot, both controllers.
fn success_plot(out: &Path, ev: &Evaluation) -> Result<String> {
    let mut body: Vec<f64> =
        ev.mismatches().iter().filter_map(|m| if let Mismatch::Body(s) = m { Some(*s) } else { None }).collect();
    body.sort_by(f64::total_cmp);
    let curves: Vec<Vec<Curve>> = Robot::ALL
        .iter()
        .map(|&robot| {
            ControllerKind::ALL
                .iter()
                .map(|&c| {
                    let rate = |s: f64| {
                        let (k, n) = ev.successes(c, Some(robot), |m| *m == Mismatch::Body(s));
                        (s * 100.0, k as f64 / n.max(1) as f64)
                    };
                    (label(c), body.iter().map(|&s| rate(s)).collect())
                })
                .collect()
        })
        .collect();
    let panels: Vec<Panel> = Robot::ALL
        .iter()
        .zip(&curves)
        .map(|(robot, lines)| Panel {
            title: robot.name().to_string(),
            lines: lines.iter().map(|(n, p)| (*n, p.as_slice())).collect(),
            y_range: Some((-0.02, 1.02)),
        })
        .collect();
    let title = "Success rate vs the body's mismatch (m_b, l, I_by all scaled)";
    line_panels(&out.join(SUCCESS_PNG), title, "mismatch [%]", "success rate", &panels)?;
    Ok(SUCCESS_PNG.to_string())
}

/// A tolerated mismatch; 0 means even the smallest tested level broke a reference.
fn rad_pct(v: Option<f64>, smallest: f64) -> String {
    match v {
        None => "not tested".into(),
        Some(0.0) => format!("below ±{:.0} %", smallest * 100.0),
        Some(s) => format!("±{:.0} %", s * 100.0),
    }
}

fn rad(v: Option<f64>) -> String {
    v.map_or("none".into(), |a| format!("{a:.2} rad"))
}

fn sci(v: f64) -> String {
    format!("{v:.2e}")
}

fn verdict_word(o: &Outcome) -> String {
    let m = &o.metrics;
    if m.success {
        "ok".into()
    } else if let Some(t) = m.time_to_fall_s {
        format!("fell {t:.2} s")
    } else if !m.within_drive_limits {
        "over drive limits".into()
    } else {
        "over friction".into()
    }
}

fn markdown(ev: &Evaluation, files: &[String]) -> String {
    let mut s = String::new();
    let n = ev.outcomes.len();
    let refs = ev.references();
    let mm = ev.mismatches();
    let _ = writeln!(s, "# balbot evaluate: the paper's law against an LQR baseline\n");
    let _ = writeln!(
        s,
        "{} matrix: {n} cells = 2 controllers × {} references × {} robots × {} models, each a `balbot sim` run \
         (sampled at 1 kHz, body form); {:.1} s on {} threads. Every cell's figures are in `{CELLS_CSV}`.\n",
        if ev.quick { "Quick" } else { "Full" },
        refs.len(),
        Robot::ALL.len(),
        mm.len(),
        ev.elapsed_s,
        ev.threads
    );
    let _ = writeln!(s, "## How to read it\n");
    let _ = writeln!(
        s,
        "- **Success**: did not fall (|α| < π/2), stayed within the robot's published drive limits (peak \
         torque, motor speed relative to the body) and the friction (no lift-off, μ required ≤ μ where given). \
         On ideal robots the limits are judged, not applied; on real ones the drives clamp.\n\
         - **Ideal** robots: published parameters, perfect drives and sensors. **Real**: drive limits, torque \
         lag and delay, encoders, and a raw IMU through the plant's estimator.\n\
         - **Mismatch**: the controller's model differs from the plant. `body ±x %` scales the body's mass, \
         centre-of-mass height and pitch inertia together (what a payload or a battery moves); `random #i` \
         draws each of the ten parameters within ±20 % (seeded, reproducible).\n\
         - **e_α** is α − α_d of each law's own α_d: the same reference for the lean, sine and tilts; on the \
         motion goals (push, velocity steps, figure eight) each law leans as it needs, and the position error \
         from the shared reference path is the figure to compare.\n\
         - The **region of attraction** is the largest initial tilt recovered with every smaller tilt \
         recovered too (exact model).\n"
    );
    verdict(&mut s, ev);
    roa_section(&mut s, ev);
    mismatch_section(&mut s, ev);
    exact_section(&mut s, ev);
    let _ = writeln!(s, "## Plots\n");
    for f in files.iter().filter(|f| f.ends_with(".png")) {
        let _ = writeln!(s, "- [`{f}`]({f})");
    }
    let _ = writeln!(s);
    designs_section(&mut s, &ev.designs);
    let r = &ev.reproduction;
    let _ = writeln!(s, "## Reproduction\n");
    let _ = writeln!(
        s,
        "The paper's Fig. 2 as published (`paper-fig2`: paper form, the law at every integrator stage) through \
         the simulator entry every cell runs (`simulate_run`): max |e_α − closed form| = {:.2e} rad over {} rows (the closed form of \
         ë + K_d ė + K_p e = 0). The matrix runs the law sampled at 1 kHz with the torque held per period, as \
         the two processes do: its own lean cell (NXTway-GS ideal, exact model) is {} from the closed form.\n",
        r.max_deviation_rad,
        r.rows,
        r.sampled_max_deviation_rad.map_or("not in this matrix".into(), |d| format!("{d:.2e} rad at most"))
    );
    s
}

fn verdict(s: &mut String, ev: &Evaluation) {
    let _ = writeln!(s, "## Verdict\n");
    let (p, l) = (ControllerKind::Paper, ControllerKind::Lqr);
    let list = |c: ControllerKind, r: Reference| -> Vec<&'static str> {
        Robot::ALL
            .iter()
            .filter(|&&robot| ev.exact(c, r, robot).is_some_and(|o| o.metrics.success))
            .map(|r| r.name())
            .collect()
    };
    let fmt = |v: Vec<&str>| if v.is_empty() { "none".to_string() } else { v.join(", ") };
    let _ = writeln!(
        s,
        "- **The π/3 lean** (exact model): the paper law succeeds on {}; LQR on {}.",
        fmt(list(p, Reference::Lean)),
        fmt(list(l, Reference::Lean))
    );
    let lean: Vec<String> = Robot::ALL
        .iter()
        .filter_map(|&r| {
            let (a, b) = (ev.exact(p, Reference::Lean, r)?, ev.exact(l, Reference::Lean, r)?);
            (!a.metrics.fell && !b.metrics.fell).then(|| {
                format!("{} {} vs {} rad", r.name(), sci(a.metrics.final_e_alpha_rad), sci(b.metrics.final_e_alpha_rad))
            })
        })
        .collect();
    let _ = writeln!(
        s,
        "  Where neither fell, |e_α| left over the last second (paper vs LQR): {} — the linear feed-forward, \
         right at upright, is wrong at π/3.",
        fmt(lean.iter().map(String::as_str).collect())
    );
    let roa: Vec<String> = Robot::ALL
        .iter()
        .map(|&r| {
            format!("{} {} vs {}", r.name(), rad(ev.region_of_attraction(p, r)), rad(ev.region_of_attraction(l, r)))
        })
        .collect();
    let _ = writeln!(s, "- **Region of attraction** (paper vs LQR): {}.", roa.join("; "));
    let sine: Vec<String> = Robot::ALL
        .iter()
        .filter_map(|&r| {
            let (a, b) = (ev.exact(p, Reference::Sine, r)?, ev.exact(l, Reference::Sine, r)?);
            let ratio = b.metrics.rms_e_alpha_rad / a.metrics.rms_e_alpha_rad.max(f64::MIN_POSITIVE);
            let result = if a.metrics.success && b.metrics.success {
                String::new()
            } else {
                format!(", paper {} / LQR {}", verdict_word(a), verdict_word(b))
            };
            Some(format!(
                "{} {} vs {} rad ({ratio:.1}×{result})",
                r.name(),
                sci(a.metrics.rms_e_alpha_rad),
                sci(b.metrics.rms_e_alpha_rad)
            ))
        })
        .collect();
    let _ = writeln!(
        s,
        "- **Tracking α_d(t) = 0.05 sin(t/10)** for 60 s, RMS e_α paper vs LQR (LQR/paper; up to a fall): {}.",
        fmt(sine.iter().map(String::as_str).collect())
    );
    let motion: Vec<String> = Robot::ALL
        .iter()
        .filter_map(|&r| {
            let pairs: Vec<(f64, f64)> = ev
                .references()
                .into_iter()
                .filter(Reference::is_motion)
                .filter_map(|m| {
                    let (a, b) = (ev.exact(p, m, r)?, ev.exact(l, m, r)?);
                    (a.metrics.success && b.metrics.success)
                        .then_some((a.metrics.max_position_error_m?, b.metrics.max_position_error_m?))
                })
                .collect();
            (!pairs.is_empty()).then(|| {
                let ratio =
                    (pairs.iter().map(|(a, b)| (b / a.max(1e-12)).ln()).sum::<f64>() / pairs.len() as f64).exp();
                format!("{} {:.1}× over {} goals", r.name(), ratio, pairs.len())
            })
        })
        .collect();
    let _ = writeln!(
        s,
        "- **Motion goals** (push, velocity steps, figure eight; both succeeded): LQR's max position error over \
         the paper law's, geometric mean: {}.",
        fmt(motion.iter().map(String::as_str).collect())
    );
    let energy: Vec<String> = Robot::ALL
        .iter()
        .filter_map(|&r| {
            let ratios: Vec<f64> = ev
                .references()
                .into_iter()
                .filter_map(|x| {
                    let (a, b) = (ev.exact(p, x, r)?, ev.exact(l, x, r)?);
                    (a.metrics.success && b.metrics.success && a.metrics.drive_energy_j > 0.0)
                        .then(|| b.metrics.drive_energy_j / a.metrics.drive_energy_j)
                })
                .collect();
            (!ratios.is_empty()).then(|| {
                let mean = (ratios.iter().map(|x| x.ln()).sum::<f64>() / ratios.len() as f64).exp();
                format!("{} {mean:.2}× over {} references", r.name(), ratios.len())
            })
        })
        .collect();
    let _ = writeln!(
        s,
        "- **Drive energy** (exact model, both succeeded): LQR's over the paper law's, geometric mean: {}.",
        fmt(energy.iter().map(String::as_str).collect())
    );
    let wrong = |m: &Mismatch| *m != EXACT;
    let (pk, pn) = ev.successes(p, None, wrong);
    let (lk, ln) = ev.successes(l, None, wrong);
    let _ = writeln!(
        s,
        "- **With a wrong model** (every mismatch but exact, all robots and references): the paper law succeeds \
         in {pk}/{pn} runs, LQR in {lk}/{ln}; with the exact model {}/{} and {}/{}.",
        ev.successes(p, None, |m| *m == EXACT).0,
        ev.successes(p, None, |m| *m == EXACT).1,
        ev.successes(l, None, |m| *m == EXACT).0,
        ev.successes(l, None, |m| *m == EXACT).1
    );
    let tolerated: Vec<String> = Robot::ALL
        .iter()
        .map(|&r| {
            let smallest = ev.body_levels().first().copied().unwrap_or(f64::INFINITY);
            let t = |c| rad_pct(ev.tolerated_mismatch(c, r), smallest);
            format!("{} {} vs {}", r.name(), t(p), t(l))
        })
        .collect();
    let _ = writeln!(
        s,
        "- **Body mismatch tolerated** (the largest ±x % at which every reference that succeeds with the exact \
         model still does, paper vs LQR): {}.",
        tolerated.join("; ")
    );
    let (mut paper_only, mut lqr_only, mut both, mut neither) = (Vec::new(), Vec::new(), 0, 0);
    for o in ev.outcomes.iter().filter(|o| o.cell.controller == p) {
        let Some(other) = ev.get(l, o.cell.reference, o.cell.robot, o.cell.mismatch) else { continue };
        let what = || format!("{} / {} / {}", o.cell.reference.name(), o.cell.robot.name(), o.cell.mismatch.name());
        match (o.metrics.success, other.metrics.success) {
            (true, false) => paper_only.push(what()),
            (false, true) => lqr_only.push(what()),
            (true, true) => both += 1,
            (false, false) => neither += 1,
        }
    }
    let few = |v: &[String]| {
        let shown: Vec<&str> = v.iter().take(8).map(String::as_str).collect();
        if v.len() > shown.len() {
            format!("{} (and {} more)", shown.join("; "), v.len() - shown.len())
        } else {
            shown.join("; ")
        }
    };
    let _ = writeln!(
        s,
        "- **Cell by cell**: both succeed in {both}, neither in {neither}; only the paper law in {} ({}); only LQR in {} ({}).\n",
        paper_only.len(),
        few(&paper_only),
        lqr_only.len(),
        few(&lqr_only)
    );
}

fn roa_section(s: &mut String, ev: &Evaluation) {
    let _ = writeln!(s, "## Region of attraction (exact model)\n");
    let tilts = ev.tilts();
    let _ = write!(s, "| robot | controller | largest tilt recovered |");
    for a in tilts {
        let _ = write!(s, " {a:.2} |");
    }
    let _ = writeln!(s, "\n|---|---|---|{}", "---|".repeat(tilts.len()));
    for robot in Robot::ALL {
        for c in ControllerKind::ALL {
            let _ = write!(s, "| {} | {} | {} |", robot.name(), label(c), rad(ev.region_of_attraction(c, robot)));
            for &a in tilts {
                let cell = ev.exact(c, Reference::Tilt(a), robot).map_or("—".into(), verdict_word);
                let _ = write!(s, " {cell} |");
            }
            let _ = writeln!(s);
        }
    }
    let _ = writeln!(s);
}

fn mismatch_section(s: &mut String, ev: &Evaluation) {
    let _ = writeln!(s, "## Success rate versus mismatch\n");
    let mm = ev.mismatches();
    let mut body: Vec<Mismatch> = mm.iter().copied().filter(|m| matches!(m, Mismatch::Body(_))).collect();
    body.sort_by(|a, b| match (a, b) {
        (Mismatch::Body(x), Mismatch::Body(y)) => x.total_cmp(y),
        _ => std::cmp::Ordering::Equal,
    });
    let draws = mm.iter().filter(|m| matches!(m, Mismatch::Random(_))).count();
    let _ = write!(s, "Successes over the {} references per model.\n\n| robot | controller |", ev.references().len());
    for m in &body {
        let _ = write!(s, " {} |", m.name());
    }
    let _ = writeln!(s, " {draws} random draws | all |");
    let _ = writeln!(s, "|---|---|{}---|---|", "---|".repeat(body.len()));
    for robot in Robot::ALL {
        for c in ControllerKind::ALL {
            let _ = write!(s, "| {} | {} |", robot.name(), label(c));
            for m in &body {
                let (k, n) = ev.successes(c, Some(robot), |x| x == m);
                let _ = write!(s, " {k}/{n} |");
            }
            let (k, n) = ev.successes(c, Some(robot), |x| matches!(x, Mismatch::Random(_)));
            let (ka, na) = ev.successes(c, Some(robot), |_| true);
            let _ = writeln!(s, " {k}/{n} | {ka}/{na} |");
        }
    }
    let _ = writeln!(s, "\n![success versus mismatch]({SUCCESS_PNG})\n");
}

fn exact_section(s: &mut String, ev: &Evaluation) {
    let _ = writeln!(s, "## Results with the exact model\n");
    let _ = writeln!(
        s,
        "Per robot, each reference: success, RMS, max and final (last second) |e_α| [rad], max |α| [rad], peak |τ| [N·m], peak motor \
         speed [rad/s], drive energy [J], max position error [m] (motion goals); paper law, then LQR.\n"
    );
    for robot in Robot::ALL {
        let _ = writeln!(s, "### {}\n", robot.name());
        let _ = writeln!(s, "| reference | controller | result | RMS e_α | max e_α | final e_α | max α | peak τ | peak speed | energy | pos. error |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
        for r in ev.references() {
            for c in ControllerKind::ALL {
                let Some(o) = ev.exact(c, r, robot) else { continue };
                let m = &o.metrics;
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    r.name(),
                    label(c),
                    verdict_word(o),
                    sci(m.rms_e_alpha_rad),
                    sci(m.max_e_alpha_rad),
                    sci(m.final_e_alpha_rad),
                    sci(m.max_alpha_rad),
                    sci(m.peak_tau_nm),
                    sci(m.peak_wheel_speed_rad_s),
                    sci(m.drive_energy_j),
                    m.max_position_error_m.map_or("—".into(), sci)
                );
            }
        }
        let _ = writeln!(s);
    }
}

fn complex(v: &[Complex<f64>]) -> String {
    let mut v = v.to_vec();
    v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
    v.iter()
        .map(|z| if z.im.abs() < 1e-9 { format!("{:.4}", z.re) } else { format!("{:.4}{:+.4}i", z.re, z.im) })
        .collect::<Vec<_>>()
        .join(", ")
}

fn matrix<R: nalgebra::Dim, C: nalgebra::Dim, S: nalgebra::RawStorage<f64, R, C>>(
    m: &nalgebra::Matrix<f64, R, C, S>,
) -> String {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| format!("{:>12.5e}", m[(i, j)])).collect::<Vec<_>>().join(" "))
        .collect::<Vec<_>>()
        .join("\n")
}

fn designs_section(s: &mut String, designs: &[RobotDesign]) {
    let _ = writeln!(s, "## The LQR designs\n");
    let _ = writeln!(
        s,
        "Body form, linearised about upright and at rest (central differences of the full model), ZOH at 1 ms, \
         discrete Riccati; forward state (φ̄, α, φ̄̇, α̇) with τ1 = τ2 = u_f, yaw state (θ, θ̇) with \
         τ1 = −τ2 = u_y; weights by Bryson's rule (`LqrWeights::bryson`). u = u_ff − K (x − x_ref).\n"
    );
    for d in designs {
        let (f, y) = (&d.design.forward, &d.design.yaw);
        let _ = writeln!(s, "### {}\n", d.robot.name());
        let _ = writeln!(s, "```text");
        let _ = writeln!(
            s,
            "Q_forward =\n{}\nR_forward = {:.5e}",
            matrix(&d.weights.q_forward_matrix()),
            d.weights.r_forward
        );
        let _ = writeln!(s, "Q_yaw =\n{}\nR_yaw = {:.5e}", matrix(&d.weights.q_yaw_matrix()), d.weights.r_yaw);
        let _ = writeln!(s, "A_forward =\n{}\nB_forward =\n{}", matrix(&f.a), matrix(&f.b));
        let _ = writeln!(s, "A_yaw =\n{}\nB_yaw =\n{}", matrix(&y.a), matrix(&y.b));
        let _ = writeln!(s, "K_forward = {}\nK_yaw     = {}", matrix(&f.k.transpose()), matrix(&y.k.transpose()));
        let _ = writeln!(s, "eig(A − B K), forward [1/s]: {}", complex(&d.forward_eig));
        let _ = writeln!(s, "eig(A − B K), yaw [1/s]:     {}", complex(&d.yaw_eig));
        let _ = writeln!(s, "ln(eig(Φ − Γ K))/T, forward: {}", complex(&f.poles_s));
        let _ = writeln!(s, "ln(eig(Φ − Γ K))/T, yaw:     {}", complex(&y.poles_s));
        let _ = writeln!(s, "```\n");
    }
}
