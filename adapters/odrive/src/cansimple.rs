//! ODrive's CANSimple protocol: the frames a host sends an axis and the
//! ones it answers with, for firmware 0.5.x (ODrive v3.6) and 0.6.x
//! (ODrive Pro, S1, Micro). An axis is a node; a frame's identifier is
//! `node_id << 5 | command_id`; every number is little-endian.
//!
//! Written here rather than taken from the registry: the CANSimple crates
//! there cover one firmware generation each (or need a newer compiler than
//! balbot's), and the codec is a page of fixed layouts, tested below
//! against bytes worked out by hand from ODrive's protocol table.

use crate::frame::CanFrame;

/// The firmware generations whose layouts differ (heartbeat, errors).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Firmware {
    /// 0.5.x: ODrive v3.6. Requests must be remote frames.
    #[serde(rename = "0.5")]
    V05,
    /// 0.6.x: ODrive Pro, S1, Micro.
    #[serde(rename = "0.6")]
    V06,
}

/// Command identifiers (the low five bits of the frame identifier).
pub mod cmd {
    pub const HEARTBEAT: u8 = 0x01;
    pub const ESTOP: u8 = 0x02;
    /// 0.6: active errors and disarm reason; 0.5: the motor error.
    pub const GET_ERROR: u8 = 0x03;
    pub const SET_AXIS_STATE: u8 = 0x07;
    pub const GET_ENCODER_ESTIMATES: u8 = 0x09;
    pub const SET_CONTROLLER_MODE: u8 = 0x0b;
    pub const SET_INPUT_TORQUE: u8 = 0x0e;
    pub const GET_IQ: u8 = 0x14;
    pub const CLEAR_ERRORS: u8 = 0x18;
}

/// Axis states (ODrive's `AxisState`).
pub mod axis_state {
    pub const UNDEFINED: u8 = 0;
    pub const IDLE: u8 = 1;
    pub const CLOSED_LOOP_CONTROL: u8 = 8;
}

/// `ControlMode::TORQUE_CONTROL`.
pub const TORQUE_CONTROL: u32 = 1;
/// `InputMode::PASSTHROUGH`: the torque setpoint is applied as sent.
pub const PASSTHROUGH: u32 = 1;

/// The axis error bit a watchdog timeout sets.
pub fn watchdog_error(fw: Firmware) -> u32 {
    match fw {
        Firmware::V05 => 0x800,
        Firmware::V06 => 0x0100_0000,
    }
}

/// Nodes 0..=63 (six bits of the identifier).
pub const MAX_NODE_ID: u8 = 0x3f;

/// The frame identifier of `command` for `node`.
pub fn frame_id(node: u8, command: u8) -> u16 {
    u16::from(node & MAX_NODE_ID) << 5 | u16::from(command & 0x1f)
}

/// The node and command of a frame identifier.
pub fn split_id(id: u16) -> (u8, u8) {
    ((id >> 5) as u8 & MAX_NODE_ID, (id & 0x1f) as u8)
}

fn frame(node: u8, command: u8, data: &[u8]) -> CanFrame {
    let mut f = CanFrame { id: frame_id(node, command), len: data.len().min(8) as u8, ..CanFrame::default() };
    f.data[..usize::from(f.len)].copy_from_slice(&data[..usize::from(f.len)]);
    f
}

/// Two little-endian words side by side, the layout of every 8-byte CANSimple message.
fn two_words(node: u8, command: u8, low: [u8; 4], high: [u8; 4]) -> CanFrame {
    let mut data = [0u8; 8];
    data[..4].copy_from_slice(&low);
    data[4..].copy_from_slice(&high);
    frame(node, command, &data)
}

/// `Set_Input_Torque`: the motor torque setpoint [N·m].
pub fn set_input_torque(node: u8, torque_nm: f32) -> CanFrame {
    frame(node, cmd::SET_INPUT_TORQUE, &torque_nm.to_le_bytes())
}

/// `Set_Axis_State`.
pub fn set_axis_state(node: u8, state: u8) -> CanFrame {
    frame(node, cmd::SET_AXIS_STATE, &u32::from(state).to_le_bytes())
}

/// `Set_Controller_Mode`: torque control, inputs passed through.
pub fn set_torque_mode(node: u8) -> CanFrame {
    two_words(node, cmd::SET_CONTROLLER_MODE, TORQUE_CONTROL.to_le_bytes(), PASSTHROUGH.to_le_bytes())
}

/// `Estop`: the axis disarms at once.
pub fn estop(node: u8) -> CanFrame {
    frame(node, cmd::ESTOP, &[])
}

/// `Clear_Errors` (0.6 takes an `identify` byte; 0.5 none).
pub fn clear_errors(node: u8, fw: Firmware) -> CanFrame {
    match fw {
        Firmware::V05 => frame(node, cmd::CLEAR_ERRORS, &[]),
        Firmware::V06 => frame(node, cmd::CLEAR_ERRORS, &[0]),
    }
}

/// A request for a value the axis does not send by itself (`Get_Iq`,
/// `Get_Error`): a remote frame, which both generations answer.
pub fn request(node: u8, command: u8) -> CanFrame {
    CanFrame { id: frame_id(node, command), len: 8, rtr: true, ..CanFrame::default() }
}

/// What an axis sends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Message {
    Heartbeat {
        axis_error: u32,
        axis_state: u8,
        /// 0.6: the last procedure's result; 0.5: the motor flags byte.
        procedure_result: u8,
    },
    /// Position [turns] and velocity [turns/s] of the motor.
    EncoderEstimates { pos_turns: f32, vel_turns_s: f32 },
    /// Quadrature current setpoint and measurement [A].
    Iq { setpoint_a: f32, measured_a: f32 },
    /// 0.6: active errors and the reason the axis disarmed; 0.5: the motor error.
    Error { active: u32, disarm_reason: u32 },
}

/// A decoded frame: the node it came from and what it says.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FromAxis {
    pub node: u8,
    pub message: Message,
}

fn u32_at(d: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([d[at], d[at + 1], d[at + 2], d[at + 3]])
}

fn f32_at(d: &[u8], at: usize) -> f32 {
    f32::from_bits(u32_at(d, at))
}

/// Decode a frame an axis sent; None for commands (host → axis), remote
/// frames and frames too short for their layout.
pub fn decode(frame: &CanFrame, fw: Firmware) -> Option<FromAxis> {
    if frame.rtr {
        return None;
    }
    let (node, command) = split_id(frame.id);
    let d = frame.payload();
    let message = match command {
        cmd::HEARTBEAT if d.len() >= 5 => Message::Heartbeat {
            axis_error: u32_at(d, 0),
            axis_state: d[4],
            procedure_result: d.get(5).copied().unwrap_or(0),
        },
        cmd::GET_ENCODER_ESTIMATES if d.len() >= 8 => {
            Message::EncoderEstimates { pos_turns: f32_at(d, 0), vel_turns_s: f32_at(d, 4) }
        }
        cmd::GET_IQ if d.len() >= 8 => Message::Iq { setpoint_a: f32_at(d, 0), measured_a: f32_at(d, 4) },
        cmd::GET_ERROR if d.len() >= 8 => match fw {
            Firmware::V06 => Message::Error { active: u32_at(d, 0), disarm_reason: u32_at(d, 4) },
            // 0.5: a u64 motor error; its low word carries every defined bit.
            Firmware::V05 => Message::Error { active: u32_at(d, 0), disarm_reason: 0 },
        },
        _ => return None,
    };
    Some(FromAxis { node, message })
}

/// What a host sends an axis, decoded (the simulated ODrive's side).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    SetInputTorque(f32),
    SetAxisState(u8),
    SetControllerMode {
        control: u32,
        input: u32,
    },
    Estop,
    ClearErrors,
    /// A remote frame asking for `command`'s value.
    Request(u8),
}

/// Decode a frame a host sent; None for what an axis sends or a frame too short.
pub fn decode_command(frame: &CanFrame) -> Option<(u8, Command)> {
    let (node, command) = split_id(frame.id);
    if frame.rtr {
        return Some((node, Command::Request(command)));
    }
    let d = frame.payload();
    let c = match command {
        cmd::SET_INPUT_TORQUE if d.len() >= 4 => Command::SetInputTorque(f32_at(d, 0)),
        // 0.5 reads the low 16 bits; every state fits a byte.
        cmd::SET_AXIS_STATE if d.len() >= 2 => Command::SetAxisState(d[0]),
        cmd::SET_CONTROLLER_MODE if d.len() >= 8 => {
            Command::SetControllerMode { control: u32_at(d, 0), input: u32_at(d, 4) }
        }
        cmd::ESTOP => Command::Estop,
        cmd::CLEAR_ERRORS => Command::ClearErrors,
        _ => return None,
    };
    Some((node, c))
}

/// The frames an axis sends, encoded (the simulated ODrive's side).
pub fn heartbeat(node: u8, axis_error: u32, axis_state: u8, procedure_result: u8) -> CanFrame {
    let mut data = [0u8; 8];
    data[..4].copy_from_slice(&axis_error.to_le_bytes());
    data[4] = axis_state;
    data[5] = procedure_result;
    frame(node, cmd::HEARTBEAT, &data)
}

/// `Get_Encoder_Estimates` as an axis sends it.
pub fn encoder_estimates(node: u8, pos_turns: f32, vel_turns_s: f32) -> CanFrame {
    two_words(node, cmd::GET_ENCODER_ESTIMATES, pos_turns.to_le_bytes(), vel_turns_s.to_le_bytes())
}

/// `Get_Iq` as an axis answers it.
pub fn iq(node: u8, setpoint_a: f32, measured_a: f32) -> CanFrame {
    two_words(node, cmd::GET_IQ, setpoint_a.to_le_bytes(), measured_a.to_le_bytes())
}

/// `Get_Error` as an axis answers it (0.6 layout; 0.5 reads the low word).
pub fn error(node: u8, active: u32, disarm_reason: u32) -> CanFrame {
    two_words(node, cmd::GET_ERROR, active.to_le_bytes(), disarm_reason.to_le_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Bytes worked out by hand from ODrive's CANSimple table.
    #[test]
    fn frames_have_odrives_identifiers_and_bytes() {
        // Node 1, Set_Input_Torque (0x0e): id 0x20 | 0x0e = 0x2e; 1.0 f32 = 00 00 80 3f.
        let t = set_input_torque(1, 1.0);
        assert_eq!((t.id, t.payload()), (0x2e, &[0x00, 0x00, 0x80, 0x3f][..]));
        // Node 3, Set_Axis_State (0x07) closed loop (8): id 0x67, 08 00 00 00.
        let s = set_axis_state(3, axis_state::CLOSED_LOOP_CONTROL);
        assert_eq!((s.id, s.payload()), (0x67, &[8, 0, 0, 0][..]));
        // Node 0, Set_Controller_Mode (0x0b): torque control 1, passthrough 1.
        let m = set_torque_mode(0);
        assert_eq!((m.id, m.payload()), (0x0b, &[1, 0, 0, 0, 1, 0, 0, 0][..]));
        assert_eq!(estop(2).id, 0x42);
        assert_eq!(clear_errors(1, Firmware::V06).payload(), &[0]);
        assert!(clear_errors(1, Firmware::V05).payload().is_empty());
        let r = request(1, cmd::GET_IQ);
        assert_eq!((r.id, r.rtr), (0x34, true));
    }

    #[test]
    fn an_axis_frames_decode_as_odrive_lays_them_out() {
        // Node 1 heartbeat: axis_error 0x0100_0000 (watchdog, 0.6), state 8.
        let hb = CanFrame::new(0x21, &[0, 0, 0, 1, 8, 0, 1, 0]).unwrap();
        assert_eq!(
            decode(&hb, Firmware::V06),
            Some(FromAxis {
                node: 1,
                message: Message::Heartbeat {
                    axis_error: watchdog_error(Firmware::V06),
                    axis_state: 8,
                    procedure_result: 0
                }
            })
        );
        // Node 2 encoder estimates: 0.5 turns (00 00 00 3f), -2 turns/s (00 00 00 c0).
        let enc = CanFrame::new(0x49, &[0, 0, 0, 0x3f, 0, 0, 0, 0xc0]).unwrap();
        assert_eq!(
            decode(&enc, Firmware::V05).map(|m| m.message),
            Some(Message::EncoderEstimates { pos_turns: 0.5, vel_turns_s: -2.0 })
        );
        assert_eq!(decode(&CanFrame::new(0x49, &[0; 4]).unwrap(), Firmware::V06), None, "too short");
        assert_eq!(decode(&set_input_torque(1, 0.2), Firmware::V06), None, "a command, not a message");
    }

    #[test]
    fn what_one_side_encodes_the_other_decodes() {
        for (node, tau) in [(0u8, 0.0f32), (5, -0.25), (63, 3.5)] {
            assert_eq!(decode_command(&set_input_torque(node, tau)), Some((node, Command::SetInputTorque(tau))));
        }
        assert_eq!(decode_command(&set_torque_mode(4)), Some((4, Command::SetControllerMode { control: 1, input: 1 })));
        assert_eq!(decode_command(&request(7, cmd::GET_IQ)), Some((7, Command::Request(cmd::GET_IQ))));
        let m = decode(&iq(9, 1.5, 1.25), Firmware::V06).unwrap();
        assert_eq!(m, FromAxis { node: 9, message: Message::Iq { setpoint_a: 1.5, measured_a: 1.25 } });
        let e = decode(&error(9, 0x10, 0x20), Firmware::V06).unwrap().message;
        assert_eq!(e, Message::Error { active: 0x10, disarm_reason: 0x20 });
        assert_eq!(split_id(frame_id(63, 0x1f)), (63, 0x1f));
    }
}
