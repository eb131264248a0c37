//! The controller's rules: its tick core ([`tick::ControllerTick`]), the
//! per-state screening, and what it runs — the Mazur–Kędzierski law, the
//! LQR baseline and its references, the sampled controller running either,
//! the outer loops, the closed-form tilt error.

pub mod analytic;
pub mod baseline;
pub mod controller;
pub mod counters;
pub mod law;
pub mod lqr;
pub mod motion;
pub mod screen;
pub mod tick;

pub use controller::Controller;
pub use law::{Law, LawOutput, LawStatus};
