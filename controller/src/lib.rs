//! balbot's controller: the Mazur–Kędzierski balancing law, the LQR
//! baseline it is measured against, the sampled controller that runs
//! either once per control period, and the process loop that serves it
//! over iceoryx2.

pub mod cli;
pub mod output;
pub mod process;
pub mod timeline;
