//! PNG plots: the tracking errors over time (the paper's Fig. 2/3 panels)
//! and the path in the plane, drawn through one chart set-up.

use anyhow::{Context, Result};
use balbot_files::TrajectoryRow;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::path::Path;

/// A line plot of `points` (t [s], value) to a PNG file.
pub fn time_plot(path: &Path, title: &str, y_label: &str, points: &[(f64, f64)]) -> Result<()> {
    let (t_min, t_max) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let (mut lo, mut hi) = points.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    if !(lo.is_finite() && hi.is_finite() && t_min.is_finite() && t_max > t_min) {
        anyhow::bail!("nothing finite to plot for {}", path.display());
    }
    let pad = ((hi - lo) * 0.05).max(1e-12);
    lo -= pad;
    hi += pad;
    let axes = Axes { x: t_min..t_max, y: lo..hi, x_desc: "t [s]", y_desc: y_label, y_label_area: 80 };
    png(path, (900, 540), title, axes, |chart| {
        chart.draw_series(LineSeries::new(points.iter().copied(), BLUE.stroke_width(2)))?;
        Ok(())
    })
}

type Chart<'a> = ChartContext<'a, BitMapBackend<'a>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A chart's ranges and axis labels.
struct Axes<'a> {
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    x_desc: &'a str,
    y_desc: &'a str,
    y_label_area: u32,
}

/// One PNG chart: white canvas, caption, mesh with labels, then `series`.
fn png(
    path: &Path,
    size: (u32, u32),
    title: &str,
    axes: Axes,
    series: impl FnOnce(&mut Chart) -> DrawResult,
) -> Result<()> {
    let root = BitMapBackend::new(path, size).into_drawing_area();
    let draw = || -> DrawResult {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(axes.y_label_area)
            .build_cartesian_2d(axes.x, axes.y)?;
        chart.configure_mesh().x_desc(axes.x_desc).y_desc(axes.y_desc).draw()?;
        series(&mut chart)?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("{e}")).with_context(|| format!("drawing {}", path.display()))
}

/// The path in the plane: the robot's (x, y) and the reference's, on equal
/// axes (a circle stays round), to a PNG file.
pub fn path_plot(path: &Path, title: &str, robot: &[(f64, f64)], reference: &[(f64, f64)]) -> Result<()> {
    let all = robot.iter().chain(reference);
    let (x0, x1, y0, y1) = all.fold((f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY), |b, p| {
        (b.0.min(p.0), b.1.max(p.0), b.2.min(p.1), b.3.max(p.1))
    });
    if !(x0.is_finite() && x1.is_finite() && y0.is_finite() && y1.is_finite()) {
        anyhow::bail!("nothing finite to plot for {}", path.display());
    }
    // A square window around the path, 5 % margin, at least 10 cm across.
    let half = ((x1 - x0).max(y1 - y0) * 0.55).max(0.05);
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let axes =
        Axes { x: cx - half..cx + half, y: cy - half..cy + half, x_desc: "x [m]", y_desc: "y [m]", y_label_area: 70 };
    png(path, (720, 720), title, axes, |chart| {
        chart
            .draw_series(LineSeries::new(reference.iter().copied(), RED.stroke_width(1)))?
            .label("reference")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], RED));
        chart
            .draw_series(LineSeries::new(robot.iter().copied(), BLUE.stroke_width(2)))?
            .label("robot")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 20, y)], BLUE));
        chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
        Ok(())
    })
}

/// The panels a run has: e_α and e_η1 in closed loop, the path where the
/// outer loops ran. Returns the files drawn.
pub fn panels(out: &Path, name: &str, rows: &[TrajectoryRow]) -> Result<Vec<&'static str>> {
    let series = |f: fn(&TrajectoryRow) -> Option<f64>| -> Vec<(f64, f64)> {
        rows.iter().filter_map(|r| f(r).map(|v| (r.t, v))).collect()
    };
    let title = |what: &str| format!("{what} — {name}");
    let mut drawn = Vec::new();
    if rows.iter().any(|r| r.e_alpha.is_some()) {
        time_plot(&out.join("e_alpha.png"), &title("e_α(t)"), "e_α [rad]", &series(|r| r.e_alpha))?;
        time_plot(&out.join("e_eta1.png"), &title("e_η1(t)"), "e_η1 [rad/s]", &series(|r| r.e_eta1))?;
        drawn.extend(["e_alpha.png", "e_eta1.png"]);
    }
    if rows.iter().any(|r| r.x_ref.is_some()) {
        let robot: Vec<(f64, f64)> = rows.iter().map(|r| (r.x, r.y)).collect();
        let reference: Vec<(f64, f64)> = rows.iter().filter_map(|r| Some((r.x_ref?, r.y_ref?))).collect();
        path_plot(&out.join("path.png"), &format!("path — {name}"), &robot, &reference)?;
        drawn.push("path.png");
    }
    Ok(drawn)
}

/// One panel of [`line_panels`]: a title and named lines.
pub struct Panel<'a> {
    pub title: String,
    pub lines: Vec<(&'a str, &'a [(f64, f64)])>,
    /// The y axis's range; None: the data's.
    pub y_range: Option<(f64, f64)>,
}

/// Line colours in order: the first two are the paper law's and the LQR's
/// wherever both are drawn.
const PALETTE: [RGBColor; 6] = [BLUE, RED, RGBColor(0, 140, 0), RGBColor(200, 120, 0), MAGENTA, RGBColor(90, 90, 90)];

/// Panels in a two-column grid, each with its lines and a legend, to one PNG.
pub fn line_panels(path: &Path, title: &str, x_desc: &str, y_desc: &str, panels: &[Panel]) -> Result<()> {
    let rows = panels.len().div_ceil(2).max(1);
    let root = BitMapBackend::new(path, (1200, 420 * rows as u32 + 40)).into_drawing_area();
    let draw = || -> DrawResult {
        root.fill(&WHITE)?;
        let body = root.titled(title, ("sans-serif", 26))?;
        let areas = body.split_evenly((rows, 2));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let points =
                || panel.lines.iter().flat_map(|(_, p)| p.iter()).filter(|p| p.0.is_finite() && p.1.is_finite());
            let (x0, x1, y0, y1) = points()
                .fold((f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY), |b, p| {
                    (b.0.min(p.0), b.1.max(p.0), b.2.min(p.1), b.3.max(p.1))
                });
            if !(x0.is_finite() && y0.is_finite()) {
                area.titled(&format!("{}: no data", panel.title), ("sans-serif", 18))?;
                continue;
            }
            let pad = ((y1 - y0) * 0.05).max(1e-12);
            let (lo, hi) = panel.y_range.unwrap_or((y0 - pad, y1 + pad));
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(80)
                .build_cartesian_2d(x0..x1.max(x0 + 1e-12), lo..hi)?;
            chart.configure_mesh().x_desc(x_desc).y_desc(y_desc).draw()?;
            for (i, (name, line)) in panel.lines.iter().enumerate() {
                let colour = PALETTE[i % PALETTE.len()];
                chart
                    .draw_series(LineSeries::new(line.iter().copied(), colour.stroke_width(2)))?
                    .label(*name)
                    .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour));
            }
            chart.configure_series_labels().background_style(WHITE).border_style(BLACK).draw()?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("{e}")).with_context(|| format!("drawing {}", path.display()))
}
