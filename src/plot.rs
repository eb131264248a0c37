//! PNG time plots of the tracking errors (the paper's Fig. 2/3 panels).

use anyhow::{Context, Result};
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
    let root = BitMapBackend::new(path, (900, 540)).into_drawing_area();
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 24))
            .margin(15)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(t_min..t_max, lo..hi)?;
        chart.configure_mesh().x_desc("t [s]").y_desc(y_label).draw()?;
        chart.draw_series(LineSeries::new(points.iter().copied(), BLUE.stroke_width(2)))?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|e| anyhow::anyhow!("{e}")).with_context(|| format!("drawing {}", path.display()))
}
