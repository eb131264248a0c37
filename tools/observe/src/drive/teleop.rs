//! `balbot drive` without a script: teleoperation from the terminal.
//! Arrows or WASD change v and ω in steps, space stops, q quits (and
//! leaves the robot holding). Commands are live: repeated while a key
//! state holds, so the controller's deadman stops the robot if this dies.

use super::link::Link;
use super::script::KEEPALIVE;
use super::DriveArgs;
use anyhow::{Context, Result};
use balbot_model::Goal;
use ratatui::crossterm::event::{self, Event, KeyCode, KeyEventKind};
use ratatui::crossterm::{cursor, execute, terminal};
use std::io::Write;
use std::time::{Duration, Instant};

/// One key press changes the speed by this [m/s] and the yaw rate by this [rad/s].
pub const SPEED_STEP_M_S: f64 = 0.05;
pub const YAW_STEP_RAD_S: f64 = 0.2;

/// What a key asks for, from the current (v, ω).
fn key(code: KeyCode, v: f64, w: f64) -> Option<(f64, f64)> {
    Some(match code {
        KeyCode::Up | KeyCode::Char('w') => (v + SPEED_STEP_M_S, w),
        KeyCode::Down | KeyCode::Char('s') => (v - SPEED_STEP_M_S, w),
        KeyCode::Left | KeyCode::Char('a') => (v, w + YAW_STEP_RAD_S),
        KeyCode::Right | KeyCode::Char('d') => (v, w - YAW_STEP_RAD_S),
        KeyCode::Char(' ') => (0.0, 0.0),
        _ => return None,
    })
}

/// Restores the terminal however the loop ends.
struct RawMode;

impl Drop for RawMode {
    fn drop(&mut self) {
        let _ = terminal::disable_raw_mode();
    }
}

pub fn run(args: &DriveArgs) -> Result<()> {
    let mut link = Link::open(&args.instance, &args.zenoh)?;
    link.announce = false;
    link.wait_for_controller(args.connect_timeout)?;
    terminal::enable_raw_mode().context("the terminal has no raw mode (use --script for a non-interactive drive)")?;
    let _raw = RawMode;
    let mut out = std::io::stdout();
    let (mut v, mut w) = (0.0f64, 0.0f64);
    let mut last_sent = Instant::now() - KEEPALIVE;
    let mut last_pose: Option<(f64, f64, f64)> = None;
    let mut speed = 0.0;
    loop {
        if event::poll(Duration::from_millis(20))? {
            if let Event::Key(k) = event::read()? {
                if k.kind == KeyEventKind::Press {
                    if matches!(k.code, KeyCode::Char('q') | KeyCode::Esc) {
                        link.send(&Goal::Hold, 0)?;
                        break;
                    }
                    if let Some((nv, nw)) = key(k.code, v, w) {
                        (v, w) = (nv, nw);
                        last_sent = Instant::now() - KEEPALIVE;
                    }
                }
            }
        }
        link.poll()?;
        if last_sent.elapsed() >= KEEPALIVE {
            let goal = if v == 0.0 && w == 0.0 { Goal::Hold } else { Goal::Velocity { v_m_s: v, omega_rad_s: w } };
            link.send(&goal, 0)?;
            last_sent = Instant::now();
        }
        if let Some(s) = link.state {
            let pose = (s.q[0], s.q[1], s.plant_time_s());
            if let Some((x0, y0, t0)) = last_pose.filter(|p| pose.2 - p.2 >= 0.1) {
                speed = (pose.0 - x0).hypot(pose.1 - y0) / (pose.2 - t0);
                last_pose = Some(pose);
            } else if last_pose.is_none() {
                last_pose = Some(pose);
            }
            let reference = link
                .torque
                .map_or(String::new(), |t| format!("ref {:+.2} m/s {:+.2} rad/s", t.v_ref_m_s, t.omega_ref_rad_s));
            execute!(out, cursor::MoveToColumn(0), terminal::Clear(terminal::ClearType::CurrentLine))?;
            write!(
                out,
                "cmd v {v:+.2} m/s ω {w:+.2} rad/s | {reference} | measured {speed:.2} m/s, heading {:+.1}° | \
                 capped {}, rejected {} | arrows/WASD, space stop, q quit",
                s.q[2].to_degrees(),
                link.verdicts.capped,
                link.verdicts.rejected
            )?;
            out.flush()?;
        }
    }
    execute!(out, cursor::MoveToColumn(0))?;
    balbot_runtime::say!();
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_step_speed_and_yaw_rate_and_space_stops() {
        assert_eq!(key(KeyCode::Up, 0.0, 0.0), Some((SPEED_STEP_M_S, 0.0)));
        assert_eq!(key(KeyCode::Char('s'), 0.1, 0.0), Some((0.1 - SPEED_STEP_M_S, 0.0)));
        assert_eq!(key(KeyCode::Char('a'), 0.0, 0.0), Some((0.0, YAW_STEP_RAD_S)));
        assert_eq!(key(KeyCode::Right, 0.0, 0.0), Some((0.0, -YAW_STEP_RAD_S)));
        assert_eq!(key(KeyCode::Char(' '), 0.3, 0.4), Some((0.0, 0.0)));
        assert_eq!(key(KeyCode::Char('x'), 0.3, 0.4), None);
    }
}
