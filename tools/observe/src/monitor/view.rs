//! The monitor's words: one place that turns samples into lines, for the
//! plain-text snapshot and the terminal UI alike.

use super::snapshot::Watch;
use balbot_wire::{motion_mode, state_flags, torque_flags, LatencyStats, StatsSample};

/// The state and torque flags that matter to an operator, by name.
pub fn flag_names(state_flags_bits: u32, torque_flags_bits: u32) -> String {
    let mut names = Vec::new();
    for (bit, name) in [
        (state_flags::SAFE_MODE, "SAFE_MODE"),
        (state_flags::SATURATED, "SATURATED"),
        (state_flags::FALLEN, "FALLEN"),
        (state_flags::DEADLINE_MISSED, "DEADLINE_MISSED"),
        (state_flags::SKIPPED, "SKIPPED"),
        (state_flags::LOCKSTEP, "LOCKSTEP"),
    ] {
        if state_flags_bits & bit != 0 {
            names.push(name);
        }
    }
    if torque_flags_bits & torque_flags::STOOD_DOWN != 0 {
        names.push("STOOD_DOWN");
    }
    if torque_flags_bits & torque_flags::INPUT_REJECTED != 0 {
        names.push("INPUT_REJECTED");
    }
    if names.is_empty() {
        "none".to_string()
    } else {
        names.join(" ")
    }
}

fn us(ns: u64) -> String {
    format!("{:.1}", ns as f64 / 1e3)
}

fn latency(name: &str, l: &LatencyStats) -> String {
    let [a, b, c, d] = l.last_second_ns;
    let [e, f, g, h] = l.since_start_ns;
    format!(
        "{name:<11} p50 {} p99 {} p99.9 {} max {} µs (last second); since start p50 {} p99 {} p99.9 {} max {} µs",
        us(a),
        us(b),
        us(c),
        us(d),
        us(e),
        us(f),
        us(g),
        us(h)
    )
}

/// The plant's and the controller's stats lines.
pub fn stats_lines(plant: Option<&StatsSample>, controller: Option<&StatsSample>) -> Vec<String> {
    let mut out = Vec::new();
    match plant {
        Some(p) => {
            out.push(format!(
                "plant       {} ticks, {} answered in time, {} misses, {} skipped, {} safe-mode entries ({} ticks), {} rejected, up {:.1} s",
                p.ticks, p.answered, p.misses, p.skipped, p.safe_mode_entries, p.safe_mode_ticks, p.rejected_inputs,
                p.uptime_ns as f64 * 1e-9
            ));
            out.push(latency("round trip", &p.round_trip));
            out.push(latency("jitter", &p.jitter));
        }
        None => out.push("plant       no stats (balbot/<instance>/stats/plant silent)".to_string()),
    }
    match controller {
        Some(c) => {
            out.push(format!(
                "controller  {} states, {} torques, {} skipped, {} rejected, {} new plant sessions",
                c.ticks, c.answered, c.skipped, c.rejected_inputs, c.restarts
            ));
            out.push(latency("compute", &c.compute));
        }
        None => out.push("controller  no stats (balbot/<instance>/stats/controller silent)".to_string()),
    }
    out
}

/// The goal line: the newest command and the reference the controller tracks.
pub fn goal_line(w: &Watch) -> String {
    let cmd = match w.command {
        Some(c) if c.mode == motion_mode::VELOCITY => {
            format!("velocity v {:+.2} m/s ω {:+.2} rad/s", c.v_m_s, c.omega_rad_s)
        }
        Some(c) if c.mode == motion_mode::POSE => {
            format!("pose x {:+.2} y {:+.2} m θ {:+.2} rad", c.x_m, c.y_m, c.theta_rad)
        }
        Some(_) => "hold".to_string(),
        None => "no command seen".to_string(),
    };
    let reference = match w.torque {
        Some(t) if t.has(torque_flags::MOTION) => format!(
            "; reference x {:+.3} y {:+.3} m θ {:+.3} rad v {:+.3} m/s ω {:+.3} rad/s, {} capped, {} rejected",
            t.x_ref_m,
            t.y_ref_m,
            t.theta_ref_rad,
            t.v_ref_m_s,
            t.omega_ref_rad_s,
            t.capped_commands,
            t.rejected_commands
        ),
        _ => "; outer loops off".to_string(),
    };
    format!("goal        {cmd}{reference}")
}

/// The robot's lines: time, pitch, wheels, torque, flags.
pub fn robot_lines(w: &Watch) -> Vec<String> {
    let Some(s) = w.state else { return vec!["no state yet".to_string()] };
    let t = w.torque.filter(|t| t.seq <= s.seq);
    let of = |v: f64, limit: Option<f64>, unit: &str| {
        limit.map_or(String::new(), |m| format!(" ({:.0} % of the {m} {unit} limit)", 100.0 * v.abs() / m))
    };
    let lim = w.limits.unwrap_or_default();
    let tau_peak = s.delivered_tau_nm[0].abs().max(s.delivered_tau_nm[1].abs());
    let speed_peak = (s.eta[0] - s.alpha_dot).abs().max((s.eta[1] - s.alpha_dot).abs());
    let (alpha_d, e_alpha, tflags) = t.map_or((f64::NAN, f64::NAN, 0), |t| (t.alpha_d_rad, t.e_alpha_rad, t.flags));
    vec![
        format!("robot       {} — state {}, plant time {:.3} s", w.instance, s.seq, s.plant_time_s()),
        format!("alpha       {:+.5} rad   alpha_d {:+.5} rad   e_alpha {:+.3e} rad", s.q[5], alpha_d, e_alpha),
        format!(
            "wheels      eta1 {:+.3} eta2 {:+.3} rad/s{}   pose x {:+.3} y {:+.3} m θ {:+.3} rad",
            s.eta[0],
            s.eta[1],
            of(speed_peak, lim.max_wheel_speed_rad_s, "rad/s"),
            s.q[0],
            s.q[1],
            s.q[2]
        ),
        format!(
            "tau         {:+.4} {:+.4} N m delivered{} (commanded {})",
            s.delivered_tau_nm[0],
            s.delivered_tau_nm[1],
            of(tau_peak, lim.max_torque_nm, "N m"),
            t.map_or("-".to_string(), |t| format!("{:+.4} {:+.4}", t.tau_nm[0], t.tau_nm[1]))
        ),
        format!(
            "flags       now: {}; since attaching: {}",
            flag_names(s.flags, tflags),
            flag_names(w.flags_seen, w.torque_flags_seen)
        ),
    ]
}

/// The whole snapshot as text.
pub fn text(w: &Watch) -> String {
    let mut lines = robot_lines(w);
    lines.push(goal_line(w));
    lines.extend(stats_lines(w.plant_stats.as_ref(), w.controller_stats.as_ref()));
    lines.join("\n")
}
