//! balbot's controller: the Mazur–Kędzierski balancing law, the LQR
//! baseline it is measured against, the sampled controller that runs
//! either once per control period, and the process loop that serves it
//! over iceoryx2.

pub mod analytic;
pub mod baseline;
pub mod cli;
pub mod controller;
pub mod counters;
pub mod law;
pub mod lqr;
pub mod motion;
pub mod output;
pub mod process;
pub mod screen;
pub mod tick;

pub use controller::Controller;
pub use law::{Law, LawOutput, LawStatus};
