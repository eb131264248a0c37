//! The JSON form of the wire's samples and its JSON Schemas: one place
//! that names every field, used by the recorder, the reader and replay.

use balbot_wire::{MotionCommand, StateSample, TorqueCommand};
use serde_json::{json, Value};

fn number_array(n: usize) -> Value {
    json!({ "type": "array", "items": { "type": "number" }, "minItems": n, "maxItems": n })
}

/// JSON Schema of a `StateSample` message.
pub fn state_schema() -> Value {
    json!({
        "title": balbot_wire::STATE_TYPE_NAME,
        "type": "object",
        "properties": {
            "seq": { "type": "integer" }, "plant_time_ns": { "type": "integer" },
            "publish_time_ns": { "type": "integer" },
            "q": number_array(6), "eta": number_array(2), "alpha_dot": { "type": "number" },
            "period_ns": { "type": "integer" }, "applied_seq": { "type": "integer" },
            "delivered_tau_nm": number_array(2), "flags": { "type": "integer" },
            "drive_status": { "type": "integer" }
        }
    })
}

/// JSON Schema of a `TorqueCommand` message.
pub fn torque_schema() -> Value {
    let n = json!({ "type": "number" });
    let i = json!({ "type": "integer" });
    json!({
        "title": balbot_wire::TORQUE_TYPE_NAME,
        "type": "object",
        "properties": {
            "seq": i, "tau_nm": number_array(2), "receive_time_ns": i, "publish_time_ns": i,
            "alpha_d_rad": n, "e_alpha_rad": n, "e_eta_rad_s": number_array(2), "flags": i,
            "capped_commands": i, "x_ref_m": n, "y_ref_m": n, "theta_ref_rad": n, "v_ref_m_s": n,
            "omega_ref_rad_s": n, "rejected_commands": i
        }
    })
}

/// JSON Schema of a `MotionCommand` message.
pub fn command_schema() -> Value {
    let n = json!({ "type": "number" });
    let i = json!({ "type": "integer" });
    json!({
        "title": balbot_wire::COMMAND_TYPE_NAME,
        "type": "object",
        "properties": {
            "seq": i, "publish_time_ns": i, "start_plant_time_ns": i, "mode": i, "flags": i,
            "v_m_s": n, "omega_rad_s": n, "x_m": n, "y_m": n, "theta_rad": n
        }
    })
}

pub fn state_json(s: &StateSample) -> Value {
    json!({
        "seq": s.seq, "plant_time_ns": s.plant_time_ns, "publish_time_ns": s.publish_time_ns,
        "q": s.q, "eta": s.eta, "alpha_dot": s.alpha_dot, "period_ns": s.period_ns,
        "applied_seq": s.applied_seq, "delivered_tau_nm": s.delivered_tau_nm, "flags": s.flags,
        "drive_status": s.drive_status
    })
}

pub fn torque_json(t: &TorqueCommand) -> Value {
    json!({
        "seq": t.seq, "tau_nm": t.tau_nm, "receive_time_ns": t.receive_time_ns,
        "publish_time_ns": t.publish_time_ns, "alpha_d_rad": t.alpha_d_rad, "e_alpha_rad": t.e_alpha_rad,
        "e_eta_rad_s": t.e_eta_rad_s, "flags": t.flags, "capped_commands": t.capped_commands,
        "x_ref_m": t.x_ref_m, "y_ref_m": t.y_ref_m, "theta_ref_rad": t.theta_ref_rad,
        "v_ref_m_s": t.v_ref_m_s, "omega_ref_rad_s": t.omega_ref_rad_s, "rejected_commands": t.rejected_commands
    })
}

pub fn command_json(c: &MotionCommand) -> Value {
    json!({
        "seq": c.seq, "publish_time_ns": c.publish_time_ns, "start_plant_time_ns": c.start_plant_time_ns,
        "mode": c.mode, "flags": c.flags, "v_m_s": c.v_m_s, "omega_rad_s": c.omega_rad_s,
        "x_m": c.x_m, "y_m": c.y_m, "theta_rad": c.theta_rad
    })
}

/// Why a message does not decode.
#[derive(Debug, thiserror::Error)]
#[error("field `{0}` is missing or not a number")]
pub struct Missing(pub &'static str);

fn u(v: &Value, k: &'static str) -> Result<u64, Missing> {
    v.get(k).and_then(Value::as_u64).ok_or(Missing(k))
}

fn f(v: &Value, k: &'static str) -> Result<f64, Missing> {
    v.get(k).and_then(Value::as_f64).ok_or(Missing(k))
}

fn arr<const N: usize>(v: &Value, k: &'static str) -> Result<[f64; N], Missing> {
    let a = v.get(k).and_then(Value::as_array).ok_or(Missing(k))?;
    let mut out = [0.0; N];
    if a.len() != N {
        return Err(Missing(k));
    }
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64().ok_or(Missing(k))?;
    }
    Ok(out)
}

pub fn state_from_json(v: &Value) -> Result<StateSample, Missing> {
    Ok(StateSample {
        seq: u(v, "seq")?,
        plant_time_ns: u(v, "plant_time_ns")?,
        publish_time_ns: u(v, "publish_time_ns")?,
        q: arr(v, "q")?,
        eta: arr(v, "eta")?,
        alpha_dot: f(v, "alpha_dot")?,
        period_ns: u(v, "period_ns")?,
        applied_seq: u(v, "applied_seq")?,
        delivered_tau_nm: arr(v, "delivered_tau_nm")?,
        flags: u(v, "flags")? as u32,
        drive_status: u(v, "drive_status")? as u32,
    })
}

pub fn torque_from_json(v: &Value) -> Result<TorqueCommand, Missing> {
    Ok(TorqueCommand {
        seq: u(v, "seq")?,
        tau_nm: arr(v, "tau_nm")?,
        receive_time_ns: u(v, "receive_time_ns")?,
        publish_time_ns: u(v, "publish_time_ns")?,
        alpha_d_rad: f(v, "alpha_d_rad")?,
        e_alpha_rad: f(v, "e_alpha_rad")?,
        e_eta_rad_s: arr(v, "e_eta_rad_s")?,
        flags: u(v, "flags")? as u32,
        capped_commands: u(v, "capped_commands")? as u32,
        x_ref_m: f(v, "x_ref_m")?,
        y_ref_m: f(v, "y_ref_m")?,
        theta_ref_rad: f(v, "theta_ref_rad")?,
        v_ref_m_s: f(v, "v_ref_m_s")?,
        omega_ref_rad_s: f(v, "omega_ref_rad_s")?,
        rejected_commands: u(v, "rejected_commands")? as u32,
        reserved: 0,
    })
}

fn latency_json(l: &balbot_wire::LatencyStats) -> Value {
    json!({ "last_second_ns": l.last_second_ns, "since_start_ns": l.since_start_ns })
}

/// JSON Schema of a `StatsSample` message.
pub fn stats_schema() -> Value {
    let i = json!({ "type": "integer" });
    let lat = json!({ "type": "object", "properties": {
        "last_second_ns": { "type": "array", "items": { "type": "integer" } },
        "since_start_ns": { "type": "array", "items": { "type": "integer" } } } });
    json!({
        "title": balbot_wire::STATS_TYPE_NAME,
        "type": "object",
        "properties": {
            "seq": i, "publish_time_ns": i, "role": i, "uptime_ns": i, "ticks": i, "answered": i, "misses": i,
            "skipped": i, "safe_mode_entries": i, "safe_mode_ticks": i, "rejected_inputs": i, "restarts": i,
            "round_trip": lat, "compute": lat, "jitter": lat
        }
    })
}

pub fn stats_json(s: &balbot_wire::StatsSample) -> Value {
    json!({
        "seq": s.seq, "publish_time_ns": s.publish_time_ns, "role": s.role, "uptime_ns": s.uptime_ns,
        "ticks": s.ticks, "answered": s.answered, "misses": s.misses, "skipped": s.skipped,
        "safe_mode_entries": s.safe_mode_entries, "safe_mode_ticks": s.safe_mode_ticks,
        "rejected_inputs": s.rejected_inputs, "restarts": s.restarts,
        "round_trip": latency_json(&s.round_trip), "compute": latency_json(&s.compute), "jitter": latency_json(&s.jitter)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_survive_their_json_form_bit_for_bit() {
        let s = StateSample {
            seq: 9,
            q: [0.1, -2.0, 3.5, 1e-17, 5.0, -0.3],
            alpha_dot: 1.0 / 3.0,
            flags: 5,
            ..Default::default()
        };
        assert_eq!(state_from_json(&state_json(&s)).unwrap(), s);
        let t = TorqueCommand {
            seq: 9,
            tau_nm: [0.1 / 7.0, -1e-300],
            x_ref_m: 2.5,
            rejected_commands: 3,
            ..Default::default()
        };
        assert_eq!(torque_from_json(&torque_json(&t)).unwrap(), t);
        assert!(state_from_json(&json!({ "seq": 1 })).is_err());
    }
}
