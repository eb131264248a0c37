//! `balbot-plant`: the simulated robot as a process — the plant shell of
//! [`balbot_plant::app`] over the simulator backend, recording the CSV
//! files of balbot-files.

use balbot_files::CsvRecorder;
use balbot_plant::app;
use balbot_simulator::{SimBackend, Simulator};

fn main() -> std::process::ExitCode {
    app::main_with("balbot-plant", &CsvRecorder, |scenario| Ok(SimBackend::new(Simulator::for_scenario(scenario))))
}
