//! `balbot-plant`: the simulated robot as a process — the plant shell of
//! [`balbot_hardware::app`] over the simulator backend, recording the CSV
//! files of balbot-records.

use balbot_hardware::app;
use balbot_plant::{SimBackend, Simulator};
use balbot_records::CsvRecorder;

fn main() -> std::process::ExitCode {
    app::main_with("balbot-plant", &CsvRecorder, |scenario| Ok(SimBackend::new(Simulator::for_scenario(scenario))))
}
