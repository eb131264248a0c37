//! `balbot-check-plant` (`balbot check-plant`): does a plant-replacing
//! process keep the contract?

use balbot_check_plant::cli::{run, CheckPlantArgs};
use clap::Parser;

#[derive(Parser)]
#[command(
    name = "balbot check-plant",
    bin_name = "balbot check-plant",
    version,
    about = "Check that a plant-replacing process (a hardware adapter) keeps the contract"
)]
struct Cli {
    #[command(flatten)]
    args: CheckPlantArgs,
}

/// 0: it conforms; 1: it misses a point; 2: it could not be checked
/// (bad options, a plant that cannot start).
fn main() -> std::process::ExitCode {
    let args = Cli::parse().args;
    let mut conforms = true;
    let code = balbot_runtime::say::tool_main("balbot check-plant", || run(&args).map(|c| conforms = c));
    if conforms {
        code
    } else {
        balbot_wire::exit::Exit::Failed.into()
    }
}
