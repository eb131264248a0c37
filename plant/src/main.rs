//! `balbot-plant`: the simulated robot as a process — the plant shell of
//! [`balbot_plant::app`] over the simulator backend.

use balbot_plant::{app, SimBackend, Simulator};

fn main() -> std::process::ExitCode {
    app::main_with("balbot-plant", |scenario| Ok(SimBackend::new(Simulator::for_scenario(scenario))))
}
