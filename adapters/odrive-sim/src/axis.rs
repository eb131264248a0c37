//! One ODrive axis as the hardware-in-the-loop simulator (and the
//! adapter's tests) play it: the axis side of CANSimple as a pure state
//! machine, with time an argument. It arms only without errors, applies a
//! torque only in closed-loop torque control, clamps it to its limit,
//! trips its own watchdog when the host falls silent, and sends heartbeats
//! and encoder estimates at their configured periods. The physics behind
//! the encoder (position and speed) is the caller's.

use balbot_odrive::cansimple::{self, axis_state, cmd, Command, Firmware};
use balbot_odrive::frame::CanFrame;

/// The simulator's e-stop error bit (reported as an axis error; the
/// adapter treats every axis error alike).
pub const ESTOP_ERROR: u32 = 0x4000;

/// How one simulated axis is set up (what odrivetool would have saved).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimAxisConfig {
    pub node: u8,
    pub firmware: Firmware,
    /// `motor.config.torque_lim` [N·m, at the motor].
    pub torque_limit_nm: f32,
    /// `config.watchdog_timeout` [ns]; 0: no watchdog.
    pub watchdog_timeout_ns: u64,
    /// `can.heartbeat_rate_ms` and `can.encoder_rate_ms` [ns].
    pub heartbeat_period_ns: u64,
    pub encoder_period_ns: u64,
    /// `motor.config.torque_constant` [N·m/A].
    pub torque_constant_nm_per_a: f32,
}

/// One axis's state.
#[derive(Debug, Clone, PartialEq)]
pub struct SimAxis {
    pub cfg: SimAxisConfig,
    pub state: u8,
    pub error: u32,
    control_mode: u32,
    setpoint_nm: f32,
    last_feed_ns: u64,
    next_heartbeat_ns: u64,
    next_encoder_ns: u64,
    pos_turns: f32,
    vel_turns_s: f32,
}

impl SimAxis {
    pub fn new(cfg: SimAxisConfig) -> Self {
        Self {
            cfg,
            state: axis_state::IDLE,
            error: 0,
            control_mode: 0,
            setpoint_nm: 0.0,
            last_feed_ns: 0,
            next_heartbeat_ns: 0,
            next_encoder_ns: 0,
            pos_turns: 0.0,
            vel_turns_s: 0.0,
        }
    }

    /// The motor torque the axis delivers now [N·m].
    pub fn torque_nm(&self) -> f32 {
        if self.state == axis_state::CLOSED_LOOP_CONTROL && self.control_mode == cansimple::TORQUE_CONTROL {
            self.setpoint_nm.clamp(-self.cfg.torque_limit_nm, self.cfg.torque_limit_nm)
        } else {
            0.0
        }
    }

    /// How long the host has been silent to this axis at `now_ns` [ns].
    pub fn silent_ns(&self, now_ns: u64) -> u64 {
        now_ns.saturating_sub(self.last_feed_ns)
    }

    /// The motor's position [turns] and speed [turns/s], from the physics.
    pub fn set_motion(&mut self, pos_turns: f32, vel_turns_s: f32) {
        (self.pos_turns, self.vel_turns_s) = (pos_turns, vel_turns_s);
    }

    fn disarm(&mut self, error: u32) {
        self.error |= error;
        self.state = axis_state::IDLE;
        self.setpoint_nm = 0.0;
    }

    /// A frame on the bus at `now_ns`: acted on when it is for this axis;
    /// returns the answer to a request.
    pub fn on_frame(&mut self, frame: &CanFrame, now_ns: u64) -> Option<CanFrame> {
        let (node, command) = cansimple::decode_command(frame)?;
        if node != self.cfg.node {
            return None;
        }
        // Every frame to the node feeds the watchdog (firmware 0.5's rule).
        self.last_feed_ns = now_ns;
        match command {
            Command::SetInputTorque(nm) if nm.is_finite() => self.setpoint_nm = nm,
            Command::SetInputTorque(_) => {}
            Command::SetControllerMode { control, .. } => self.control_mode = control,
            Command::SetAxisState(axis_state::CLOSED_LOOP_CONTROL) => {
                // An axis in error does not arm.
                if self.error == 0 {
                    self.state = axis_state::CLOSED_LOOP_CONTROL;
                }
            }
            Command::SetAxisState(state) => {
                self.state = state;
                self.setpoint_nm = 0.0;
            }
            Command::Estop => self.disarm(ESTOP_ERROR),
            Command::ClearErrors => self.error = 0,
            Command::Request(cmd::GET_IQ) => {
                let iq = self.torque_nm() / self.cfg.torque_constant_nm_per_a;
                let setpoint = self.setpoint_nm / self.cfg.torque_constant_nm_per_a;
                return Some(cansimple::iq(self.cfg.node, setpoint, iq));
            }
            Command::Request(cmd::GET_ERROR) => return Some(cansimple::error(self.cfg.node, self.error, 0)),
            Command::Request(cmd::GET_ENCODER_ESTIMATES) => {
                return Some(cansimple::encoder_estimates(self.cfg.node, self.pos_turns, self.vel_turns_s));
            }
            Command::Request(_) => {}
        }
        None
    }

    /// Time passes to `now_ns`: the watchdog, then each cyclic message due, to `send`.
    pub fn poll(&mut self, now_ns: u64, mut send: impl FnMut(CanFrame)) {
        let silent_ns = now_ns.saturating_sub(self.last_feed_ns);
        let timeout = self.cfg.watchdog_timeout_ns;
        if self.state == axis_state::CLOSED_LOOP_CONTROL && timeout > 0 && silent_ns > timeout {
            self.disarm(cansimple::watchdog_error(self.cfg.firmware));
        }
        if now_ns >= self.next_heartbeat_ns {
            send(cansimple::heartbeat(self.cfg.node, self.error, self.state, 0));
            self.next_heartbeat_ns = now_ns + self.cfg.heartbeat_period_ns.max(1);
        }
        if now_ns >= self.next_encoder_ns {
            send(cansimple::encoder_estimates(self.cfg.node, self.pos_turns, self.vel_turns_s));
            self.next_encoder_ns = now_ns + self.cfg.encoder_period_ns.max(1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_odrive::cansimple::{decode, Message};

    const MS: u64 = 1_000_000;

    fn axis() -> SimAxis {
        SimAxis::new(SimAxisConfig {
            node: 1,
            firmware: Firmware::V06,
            torque_limit_nm: 0.5,
            watchdog_timeout_ns: 5 * MS,
            heartbeat_period_ns: 100 * MS,
            encoder_period_ns: MS,
            torque_constant_nm_per_a: 0.05,
        })
    }

    #[test]
    fn torque_flows_only_armed_in_torque_mode_and_within_the_limit() {
        let mut a = axis();
        a.on_frame(&cansimple::set_input_torque(1, 0.3), 0);
        assert_eq!(a.torque_nm(), 0.0, "idle");
        a.on_frame(&cansimple::set_axis_state(1, axis_state::CLOSED_LOOP_CONTROL), 0);
        assert_eq!(a.torque_nm(), 0.0, "not in torque mode");
        a.on_frame(&cansimple::set_torque_mode(1), 0);
        assert_eq!(a.torque_nm(), 0.3);
        a.on_frame(&cansimple::set_input_torque(1, 2.0), 0);
        assert_eq!(a.torque_nm(), 0.5, "clamped to the limit");
        a.on_frame(&cansimple::set_input_torque(2, -0.1), 0);
        assert_eq!(a.torque_nm(), 0.5, "another node's command");
        let iq = a.on_frame(&cansimple::request(1, cmd::GET_IQ), 0).unwrap();
        assert_eq!(decode(&iq, Firmware::V06).unwrap().message, Message::Iq { setpoint_a: 40.0, measured_a: 10.0 });
    }

    #[test]
    fn a_silent_host_trips_the_watchdog_and_an_axis_in_error_does_not_arm() {
        let mut a = axis();
        a.on_frame(&cansimple::set_torque_mode(1), 0);
        a.on_frame(&cansimple::set_axis_state(1, axis_state::CLOSED_LOOP_CONTROL), 0);
        a.on_frame(&cansimple::set_input_torque(1, 0.2), 4 * MS);
        a.poll(8 * MS, |_| {});
        assert_eq!((a.state, a.torque_nm()), (axis_state::CLOSED_LOOP_CONTROL, 0.2), "fed 4 ms ago");
        a.poll(10 * MS, |_| {});
        assert_eq!((a.state, a.torque_nm()), (axis_state::IDLE, 0.0), "6 ms silent: tripped");
        let mut sent = Vec::new();
        a.poll(110 * MS, |f| sent.push(f));
        let heartbeat = sent.iter().find_map(|f| match decode(f, Firmware::V06)?.message {
            Message::Heartbeat { axis_error, axis_state, .. } => Some((axis_error, axis_state)),
            _ => None,
        });
        assert_eq!(heartbeat, Some((cansimple::watchdog_error(Firmware::V06), axis_state::IDLE)));
        a.on_frame(&cansimple::set_axis_state(1, axis_state::CLOSED_LOOP_CONTROL), 11 * MS);
        assert_eq!(a.state, axis_state::IDLE, "in error: refuses to arm");
        a.on_frame(&cansimple::clear_errors(1, Firmware::V06), 12 * MS);
        a.on_frame(&cansimple::set_axis_state(1, axis_state::CLOSED_LOOP_CONTROL), 12 * MS);
        assert_eq!(a.state, axis_state::CLOSED_LOOP_CONTROL);
        a.on_frame(&cansimple::estop(1), 13 * MS);
        assert_eq!((a.state, a.error), (axis_state::IDLE, ESTOP_ERROR));
    }

    #[test]
    fn cyclic_messages_come_at_their_periods() {
        let mut a = axis();
        a.set_motion(1.5, -2.0);
        let mut sent = Vec::new();
        for t in 0..=200 {
            a.poll(t * MS, |f| sent.push(f));
        }
        let count = |c: u8| sent.iter().filter(|f| cansimple::split_id(f.id).1 == c).count();
        assert_eq!((count(cmd::HEARTBEAT), count(cmd::GET_ENCODER_ESTIMATES)), (3, 201));
        let enc = sent
            .iter()
            .filter_map(|f| decode(f, Firmware::V06))
            .find(|m| matches!(m.message, Message::EncoderEstimates { .. }));
        assert_eq!(enc.unwrap().message, Message::EncoderEstimates { pos_turns: 1.5, vel_turns_s: -2.0 });
    }
}
