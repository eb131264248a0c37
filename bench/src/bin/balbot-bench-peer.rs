//! The processes the benchmark suite measures beside balbot: the raw
//! iceoryx2 ping-pong (transport floor), the Unix-socket loop (the peer
//! loop), and the OS timer floor.

use balbot_bench::peer::PeerArgs;
use balbot_bench::{deadline_floor, pingpong, timer_floor, uds_loop};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "balbot-bench-peer", about = "balbot's benchmark peers")]
struct Cli {
    #[command(subcommand)]
    role: Role,
}

#[derive(Subcommand)]
enum Role {
    /// Transport floor, plant side.
    Ping(PeerArgs),
    /// Transport floor, controller side.
    Pong(PeerArgs),
    /// Unix-socket loop, plant side (real simulator).
    UdsPlant(PeerArgs),
    /// Unix-socket loop, controller side (real law).
    UdsController(PeerArgs),
    /// OS timer floor: absolute-deadline sleeps.
    Timer(PeerArgs),
    /// Deadline floor: waits nobody answers, per waiting mechanism.
    Deadline(PeerArgs),
}

fn main() -> std::process::ExitCode {
    let result = match Cli::parse().role {
        Role::Ping(a) => pingpong::ping(&a),
        Role::Pong(a) => pingpong::pong(&a),
        Role::UdsPlant(a) => uds_loop::plant(&a),
        Role::UdsController(a) => uds_loop::controller(&a),
        Role::Timer(a) => timer_floor::run(&a),
        Role::Deadline(a) => deadline_floor::run(&a),
    };
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            balbot_runtime::tell!("balbot-bench-peer: error: {e:#}");
            balbot_wire::exit::Exit::BadInput.into()
        }
    }
}
