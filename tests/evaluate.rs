//! `balbot evaluate`: the report is complete and every figure in it comes
//! from a run; the benchmark runs the same law as everything else; the LQR
//! baseline behaves as its design says.

use balbot_model::ControllerKind;
use balbot_offline::evaluate::design::{designs, PERIOD_S};
use balbot_offline::evaluate::matrix::{cells, Cell, Mismatch, Reference, Robot};
use balbot_offline::evaluate::report::{CELLS_CSV, REPORT_MD, SUCCESS_PNG};
use balbot_offline::offline::simulate_run;
use nalgebra::{Complex, DMatrix};
use std::collections::HashMap;
use std::process::Command;

#[derive(Debug, serde::Deserialize)]
struct CellRow {
    controller: String,
    reference: String,
    robot: String,
    mismatch: String,
    success: bool,
    fell: bool,
    time_to_fall_s: Option<f64>,
    rows: usize,
}

/// `balbot evaluate --quick` as a user runs it: every cell of the matrix
/// in cells.csv, each table of report.md counted from those cells, the
/// plots drawn, the designs listed.
#[test]
fn the_quick_report_has_every_cell_and_its_counts_add_up() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("ev");
    let o = Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["evaluate", "--quick", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    println!("{}", String::from_utf8_lossy(&o.stderr).trim());

    let expected = cells(true);
    let rows: Vec<CellRow> =
        csv::Reader::from_path(out.join(CELLS_CSV)).unwrap().deserialize().collect::<Result<_, _>>().unwrap();
    assert_eq!(rows.len(), expected.len(), "one row per cell");
    for (row, cell) in rows.iter().zip(&expected) {
        assert_eq!(
            (row.controller.as_str(), row.reference.clone(), row.robot.as_str(), row.mismatch.clone()),
            (cell.controller.name(), cell.reference.name(), cell.robot.name(), cell.mismatch.name()),
        );
        assert!(row.rows > 0, "{row:?} ran");
        assert_eq!(row.fell, row.time_to_fall_s.is_some(), "{row:?}");
        assert!(!(row.success && row.fell), "{row:?}");
    }

    let report = std::fs::read_to_string(out.join(REPORT_MD)).unwrap();
    for section in [
        "## Verdict",
        "## Region of attraction",
        "## Success rate versus mismatch",
        "## Results with the exact model",
        "## The LQR designs",
        "## Reproduction",
    ] {
        assert!(report.contains(section), "report.md lacks {section}");
    }
    // The success table: each (robot, controller)'s "all" column is the count of its cells.
    let mut tally: HashMap<(&str, &str), (usize, usize)> = HashMap::new();
    for r in &rows {
        let t = tally.entry((r.robot.as_str(), r.controller.as_str())).or_default();
        t.0 += usize::from(r.success);
        t.1 += 1;
    }
    for robot in Robot::ALL {
        for (c, label) in [(ControllerKind::Paper, "paper"), (ControllerKind::Lqr, "LQR")] {
            let (k, n) = tally[&(robot.name(), c.name())];
            let line = report
                .lines()
                .find(|l| l.starts_with(&format!("| {} | {label} | ", robot.name())) && l.contains("/"))
                .unwrap_or_else(|| panic!("no success row for {} {label}", robot.name()));
            assert!(line.trim_end().ends_with(&format!("| {k}/{n} |")), "{line} vs {k}/{n}");
            // The exact-model table has one line per reference.
            let results = report
                .lines()
                .filter(|l| l.contains(&format!(" | {label} | ")) && !l.contains("/"))
                .filter(|l| Reference::all(true).iter().any(|r| l.starts_with(&format!("| {} |", r.name()))))
                .count();
            assert!(results >= Reference::all(true).len(), "{} {label}: {results} result lines", robot.name());
        }
        assert!(report.contains(&format!("### {}", robot.name())), "{} has its design and results", robot.name());
    }
    assert_eq!(report.matches("K_forward =").count(), Robot::ALL.len());
    assert_eq!(report.matches("eig(A − B K), forward").count(), Robot::ALL.len());
    for png in ["e_alpha-lean-pi-3.png", "e_alpha-sine.png", "e_alpha-push.png", "e_alpha-tilt-0-30.png", SUCCESS_PNG] {
        let bytes = std::fs::read(out.join(png)).unwrap_or_else(|e| panic!("{png}: {e}"));
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 10_000, "{png} is a drawn PNG");
        assert!(report.contains(png), "report.md links {png}");
    }
}

/// With no mismatch the benchmark's paper law is the law everything else
/// runs: on the paper's Fig. 2 its e_α is the closed form's.
#[test]
fn the_benchmark_runs_the_paper_law_to_its_closed_form() {
    let r = balbot_offline::evaluate::reproduction().unwrap();
    println!(
        "paper-fig2 through the benchmark: max |e_alpha - closed form| = {:.2e} rad over {} rows",
        r.max_deviation_rad, r.rows
    );
    assert!(r.rows > 1000 && r.max_deviation_rad < 1e-6, "{r:?}");
}

/// LQR from a small tilt decays as its design says: the slowest mode's
/// amplitude wᵀx (w its left eigenvector of Φ − ΓK) shrinks at ln|z|/T.
#[test]
fn the_lqr_on_a_small_tilt_decays_at_its_closed_loop_rate() {
    for robot in [Robot::NxtIdeal, Robot::CyberpodIdeal] {
        let cell = Cell {
            controller: ControllerKind::Lqr,
            reference: Reference::Tilt(0.01),
            robot,
            mismatch: Mismatch::Body(0.0),
        };
        let rows = simulate_run(&cell.scenario().unwrap()).unwrap().rows;
        let design = designs().unwrap().into_iter().find(|d| d.robot == robot).unwrap().design;
        let f = &design.forward;
        let closed = f.phi - f.gamma * f.k.transpose();
        // The slowest pole z, and its left eigenvector w: (Φ − ΓK)ᵀ w = z w,
        // so wᵀx(k) = z^k wᵀx(0) in the linear loop, whatever the other modes do.
        let slowest = f.poles_z.iter().copied().max_by(|a, b| a.norm().total_cmp(&b.norm())).unwrap();
        let m = DMatrix::from_fn(4, 4, |i, j| Complex::new(closed[(j, i)], 0.0))
            - DMatrix::<Complex<f64>>::identity(4, 4) * slowest;
        let svd = m.svd(false, true);
        let v_t = svd.v_t.unwrap();
        let (i_min, _) = svd.singular_values.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)).unwrap();
        let w: Vec<Complex<f64>> = v_t.row(i_min).iter().map(|c| c.conj()).collect();
        let amplitude = |k: usize| {
            let r = &rows[k];
            let x = [0.5 * (r.phi1 + r.phi2), r.alpha, 0.5 * (r.eta1 + r.eta2), r.alpha_dot];
            w.iter().zip(x).map(|(w, x)| w * x).sum::<Complex<f64>>().norm()
        };
        let (k1, k2) = (1000, 4000);
        let measured = (amplitude(k2) / amplitude(k1)).ln() / ((k2 - k1) as f64 * PERIOD_S);
        let designed = slowest.norm().ln() / PERIOD_S;
        println!("{}: slowest mode decays at {measured:.5} 1/s, design {designed:.5} 1/s", robot.name());
        assert!(((measured - designed) / designed).abs() < 0.01, "{robot:?}: {measured} vs {designed}");
    }
}
