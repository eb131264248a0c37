//! The monitor's terminal UI (ratatui): the robot's lines, sparklines of α
//! and τ over the last seconds, the stats; q or Esc detaches.

use super::snapshot::Watch;
use super::view;
use anyhow::Result;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
use ratatui::layout::{Constraint, Layout};
use ratatui::widgets::{Block, Paragraph, Sparkline};
use ratatui::Frame;
use std::collections::VecDeque;
use std::time::Duration;

/// Redraw period.
const FRAME: Duration = Duration::from_millis(100);

/// A sparkline's bars: the history shifted to start at 0, in µ-units of its span.
fn bars(h: &VecDeque<f64>) -> (Vec<u64>, f64, f64) {
    let (lo, hi) = h.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    if !(lo.is_finite() && hi.is_finite()) {
        return (Vec::new(), 0.0, 0.0);
    }
    let span = (hi - lo).max(1e-12);
    (h.iter().map(|v| ((v - lo) / span * 1000.0) as u64).collect(), lo, hi)
}

fn draw(f: &mut Frame, w: &Watch) {
    let mut top = view::robot_lines(w);
    top.push(view::goal_line(w));
    let stats = view::stats_lines(w.plant_stats.as_ref(), w.controller_stats.as_ref());
    let [a, b, c, d] = Layout::vertical([
        Constraint::Length(top.len() as u16 + 2),
        Constraint::Length(5),
        Constraint::Length(5),
        Constraint::Min(stats.len() as u16 + 2),
    ])
    .areas(f.area());
    f.render_widget(Paragraph::new(top.join("\n")).block(Block::bordered().title(" balbot monitor — q detaches ")), a);
    let (alpha, lo, hi) = bars(&w.alpha_history);
    f.render_widget(
        Sparkline::default()
            .data(&alpha)
            .block(Block::bordered().title(format!(" α [{lo:+.4}, {hi:+.4}] rad, last 5 s "))),
        b,
    );
    let (tau, lo, hi) = bars(&w.tau_history);
    f.render_widget(
        Sparkline::default().data(&tau).block(Block::bordered().title(format!(" τ mean [{lo:+.4}, {hi:+.4}] N m "))),
        c,
    );
    f.render_widget(Paragraph::new(stats.join("\n")).block(Block::bordered().title(" stats ")), d);
}

pub fn run(w: &mut Watch) -> Result<()> {
    let mut terminal = ratatui::init();
    let result = (|| -> Result<()> {
        loop {
            w.poll()?;
            terminal.draw(|f| draw(f, w))?;
            if event::poll(FRAME)? {
                if let Event::Key(k) = event::read()? {
                    if k.kind == KeyEventKind::Press && matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                        return Ok(());
                    }
                }
            }
        }
    })();
    ratatui::restore();
    result
}
