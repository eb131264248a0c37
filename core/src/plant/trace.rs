//! What the controller reported with each torque, as the plant records it
//! beside the tick (the wire's diagnostic fields, without the sample).

use balbot_wire::{torque_flags, TorqueCommand};

/// What the controller reported with a torque (absent in open loop).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ControlTrace {
    pub alpha_d_rad: f64,
    pub e_alpha_rad: f64,
    pub e_eta_rad_s: [f64; 2],
    /// The outer loops' reference, when they run.
    pub motion: Option<MotionTrace>,
}

/// The outer loops' reference pose and speeds, and the goals they capped.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MotionTrace {
    pub x_ref_m: f64,
    pub y_ref_m: f64,
    pub theta_ref_rad: f64,
    pub v_ref_m_s: f64,
    pub omega_ref_rad_s: f64,
    pub capped_commands: u32,
}

impl ControlTrace {
    /// What a torque command on the wire reports.
    pub fn of_command(c: &TorqueCommand) -> Self {
        Self {
            alpha_d_rad: c.alpha_d_rad,
            e_alpha_rad: c.e_alpha_rad,
            e_eta_rad_s: c.e_eta_rad_s,
            motion: c.has(torque_flags::MOTION).then_some(MotionTrace {
                x_ref_m: c.x_ref_m,
                y_ref_m: c.y_ref_m,
                theta_ref_rad: c.theta_ref_rad,
                v_ref_m_s: c.v_ref_m_s,
                omega_ref_rad_s: c.omega_ref_rad_s,
                capped_commands: c.capped_commands,
            }),
        }
    }
}
