//! balbot's controller: the Mazur–Kędzierski balancing law and the sampled
//! controller that runs it once per control period.

pub mod analytic;
pub mod controller;
pub mod law;

pub use controller::Controller;
pub use law::{Law, LawOutput, LawStatus};
