//! `balbot`: the user's command line. On the robot it runs the loop
//! (`run`), stops it (`stop`) and lists the scenarios; every other command is a tool of its own, the binary
//! `balbot-<command>` beside this one, which it runs with the arguments
//! given (git's way) — so this launcher links none of the tools' stacks
//! (plots, terminal UI, Foxglove, MCAP, Zenoh).

use anyhow::{Context, Result};
use balbot::launch::{LaunchSpec, PlantProgram};
use balbot::report;
use balbot_harness::zenoh_args::ZenohArgs;
use balbot_model::{builtin, ApplyMode, Scenario};
use balbot_runtime::{arg, WaitMode};
use balbot_wire::services::{ServiceNames, DEFAULT_INSTANCE};
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "balbot", version, about = "Real-time control for two-wheeled balancing robots")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run plant and controller as two processes over iceoryx2, in real time.
    Run(RunArgs),
    /// The operator's stop: the robot stops (shaped) and holds, whoever
    /// commands it; the commander that drove is no longer obeyed.
    Stop {
        /// Robot instance to stop.
        #[arg(long, default_value = DEFAULT_INSTANCE)]
        instance: String,
        /// Through the robot's bridge: runs `balbot-drive --stop`.
        #[command(flatten)]
        zenoh: ZenohArgs,
    },
    /// Check that a plant-replacing process (a hardware adapter) keeps the contract (balbot-check-plant).
    #[command(disable_help_flag = true)]
    CheckPlant(Tool),
    /// List the built-in scenarios, or show one's robot and drive limits.
    Scenarios {
        /// A built-in scenario name or a TOML file: print its robot's
        /// parameters, drive and sensor limits, and the plant settings.
        #[arg(long)]
        show: Option<String>,
    },
    /// Run a scenario offline, in one process, faster than real time (balbot-sim).
    #[command(disable_help_flag = true)]
    Sim(Tool),
    /// The paper's law and the LQR baseline through a matrix of references,
    /// robots and model mismatch, offline (balbot-evaluate).
    #[command(disable_help_flag = true)]
    Evaluate(Tool),
    /// Draw the PNG panels from a trajectory.csv or an MCAP recording (balbot-plot).
    #[command(disable_help_flag = true)]
    Plot(Tool),
    /// Watch a running robot: a terminal UI, --once, or Foxglove (balbot-monitor).
    #[command(disable_help_flag = true)]
    Monitor(Tool),
    /// Record a running robot's states, torques and commands to an MCAP file (balbot-record).
    #[command(disable_help_flag = true)]
    Record(Tool),
    /// Re-run a controller on a recording's states and compare its torques (balbot-replay).
    #[command(disable_help_flag = true)]
    Replay(Tool),
    /// Command a running robot: teleop from the terminal, or --script FILE (balbot-drive).
    #[command(disable_help_flag = true)]
    Drive(Tool),
    /// Put a robot on Zenoh: telemetry out, commands in, for tools on other machines (balbot-bridge).
    #[command(disable_help_flag = true)]
    Bridge(Tool),
    /// The latency benchmark: balbot beside its floors (balbot-bench).
    #[command(disable_help_flag = true)]
    Bench(Tool),
    /// Does the loop notice who watches it? (balbot-bench-observers).
    #[command(disable_help_flag = true)]
    BenchObservers(Tool),
    /// What the Zenoh bridge costs the loop (balbot-bench-bridge).
    #[command(disable_help_flag = true)]
    BenchBridge(Tool),
    /// Does a notification flood cost the loop? (balbot-bench-flood).
    #[command(disable_help_flag = true)]
    BenchFlood(Tool),
    /// The CAN bus budget of the ODrive adapter (balbot-bench-bus).
    #[command(disable_help_flag = true)]
    BenchBus(Tool),
    /// A long two-process run judged on memory, lost samples and safe mode (balbot-soak).
    #[command(disable_help_flag = true)]
    Soak(Tool),
}

/// A tool's arguments, handed on as given (its own `--help` among them).
#[derive(clap::Args)]
struct Tool {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    args: Vec<OsString>,
}

#[derive(clap::Args)]
struct RunArgs {
    /// A built-in scenario name or a TOML file.
    #[arg(default_value = builtin::DEFAULT_SCENARIO)]
    scenario: String,
    /// Tick rate [Hz] (overrides the scenario's control period).
    #[arg(long)]
    rate: Option<f64>,
    /// Run length [s] (overrides the scenario's duration); 0 runs until
    /// SIGINT/SIGTERM (Ctrl-C), in bounded memory.
    #[arg(long, allow_negative_numbers = true)]
    duration: Option<f64>,
    /// Record the run's states, torques and commands to this MCAP file
    /// (a subscriber in the launcher: the loop does not wait for it).
    #[arg(long)]
    record: Option<PathBuf>,
    /// Overwrite the --record file if it exists.
    #[arg(long, requires = "record")]
    force: bool,
    /// Put hardware in the loop: `odrive` runs balbot-odrive (the real
    /// adapter) against balbot-odrive-sim (two simulated ODrives on a CAN
    /// bus with its timing, over slcan on a pty); the trajectory is the
    /// simulated robot's.
    #[arg(long)]
    hil: Option<balbot_harness::hil::HilKind>,
    /// The simulated CAN bus's bitrate with --hil [bit/s].
    #[arg(long, default_value_t = 1_000_000, requires = "hil")]
    bitrate: u32,
    /// A fault the simulated hardware injects (`axis-error@S`, `cut@S`,
    /// `close-link@S`; see balbot-odrive-sim --help). Repeatable.
    #[arg(long, requires = "hil")]
    hil_fault: Vec<String>,
    /// When the plant applies the torque answering state k: same-tick (by the
    /// deadline within tick k) or next-tick (at tick k + 1, a fieldbus drive's timing).
    #[arg(long)]
    apply: Option<ApplyMode>,
    /// Restarts of a dead plant or controller the run may spend (0-100).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(0..=i64::from(MAX_RESPAWN)))]
    respawn: u32,
    /// How both processes wait for each other: event or spin.
    #[arg(long, default_value = "event")]
    wait: WaitMode,
    /// The plant waits for every answer: no clock, no deadline.
    #[arg(long)]
    lockstep: bool,
    /// same-tick: answer deadline as a share of the period.
    #[arg(long, default_value_t = balbot_core::plant::tick::DEFAULT_DEADLINE_FRAC, value_parser = arg::share)]
    deadline_frac: f64,
    /// |α| beyond which the robot is down, for both processes [rad]
    /// (default: π/2).
    #[arg(long, value_parser = arg::angle)]
    fall_limit: Option<f64>,
    /// The plant's watchdog: periods without a valid torque before safe mode (default 3).
    #[arg(long, value_parser = arg::at_least_one)]
    watchdog_periods: Option<u32>,
    /// Good answers that end safe mode (default 3).
    #[arg(long, value_parser = arg::at_least_one)]
    resume_after: Option<u32>,
    /// Where to write trajectory.csv, the .hgrm histograms and report.txt.
    #[arg(long, default_value = "out/run")]
    out: PathBuf,
    /// Real-time set-up: SCHED_FIFO priority 80, plant on CPU 0, controller on CPU 1.
    #[arg(long)]
    rt: bool,
    /// SCHED_FIFO priority of both loops, 1-99 (implies nothing else).
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=99))]
    priority: Option<u8>,
    /// Robot instance (services under balbot/<instance>/).
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    instance: String,
}

/// Most restarts `--respawn` may allow.
const MAX_RESPAWN: u32 = 100;

/// `--rt`: SCHED_FIFO priority for both loops.
const RT_PRIORITY: u8 = 80;

fn main() -> std::process::ExitCode {
    balbot_runtime::say::tool_main("balbot", || run(Cli::parse()))
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(args) => run_two_processes(args),
        Command::Stop { instance, zenoh } if zenoh.zenoh.is_some() => {
            let mut args: Vec<OsString> = vec!["--stop".into(), "--instance".into(), instance.into()];
            args.extend(zenoh.to_args());
            tool("drive", args)
        }
        Command::Stop { instance, .. } => {
            match balbot::stop::stop(&instance)? {
                balbot::stop::Sent::Event => {
                    balbot_runtime::say!("balbot stop: robot `{instance}` stops and holds (stop service)")
                }
                balbot::stop::Sent::Signal { pid } => balbot_runtime::say!(
                    "balbot stop: robot `{instance}` stops and holds (SIGUSR2 to its controller, pid {pid})"
                ),
            }
            Ok(())
        }
        Command::CheckPlant(t) => tool("check-plant", t.args),
        Command::Scenarios { show: Some(name) } => {
            let s = Scenario::load(&name)?;
            balbot_runtime::say_raw!("{}", balbot::show::describe_scenario(&s)?);
            Ok(())
        }
        Command::Scenarios { show: None } => {
            for name in builtin::names() {
                let s = Scenario::builtin(name).expect("listed").with_context(|| format!("built-in {name}"))?;
                balbot_runtime::say!("{name:<20} {}", s.spec.description);
            }
            Ok(())
        }
        Command::Sim(t) => tool("sim", t.args),
        Command::Evaluate(t) => tool("evaluate", t.args),
        Command::Plot(t) => tool("plot", t.args),
        Command::Monitor(t) => tool("monitor", t.args),
        Command::Record(t) => tool("record", t.args),
        Command::Replay(t) => tool("replay", t.args),
        Command::Drive(t) => tool("drive", t.args),
        Command::Bridge(t) => tool("bridge", t.args),
        Command::Bench(t) => tool("bench", t.args),
        Command::BenchObservers(t) => tool("bench-observers", t.args),
        Command::BenchBridge(t) => tool("bench-bridge", t.args),
        Command::BenchFlood(t) => tool("bench-flood", t.args),
        Command::BenchBus(t) => tool("bench-bus", t.args),
        Command::Soak(t) => tool("soak", t.args),
    }
}

/// `balbot NAME ARGS…` becomes the tool `balbot-NAME ARGS…` in this
/// process's place (its exit status, its signals, its terminal).
fn tool(name: &str, args: Vec<OsString>) -> Result<()> {
    use std::os::unix::process::CommandExt as _;
    let binary = balbot_harness::binaries::sibling(&format!("balbot-{name}")).map_err(anyhow::Error::msg)?;
    let err = std::process::Command::new(&binary).args(args).exec();
    Err(err).with_context(|| format!("running {}", binary.display()))
}

fn run_two_processes(args: RunArgs) -> Result<()> {
    // Validate everything before any process or shared memory exists.
    let mut scenario = Scenario::load(&args.scenario)?.with_overrides(args.rate, args.duration)?;
    if scenario.spec.controller.is_none() {
        anyhow::bail!("{}: open-loop scenario: `balbot run` needs a controller (use `balbot sim`)", scenario.origin);
    }
    // Two processes always run sampled (a continuous scenario's mode is
    // balbot sim's), so any apply mode holds.
    if let Some(a) = args.apply {
        scenario.spec.plant.apply = a;
    }
    let names = ServiceNames::new(&args.instance)?;
    if let Some(file) = &args.record {
        balbot::recorder::refuse_overwrite(file, args.force)?;
    }
    // A leftover of an earlier run (its launcher killed) holds the instance: name it.
    for binary in ["balbot-plant", "balbot-controller"] {
        if let Some(pid) = balbot_harness::child::find_process(binary, &args.instance) {
            anyhow::bail!(
                "{binary} (pid {pid}) already runs on robot instance `{}`: stop it (`kill {pid}`) or use another --instance",
                args.instance
            );
        }
    }
    let hil = args
        .hil
        .map(|kind| {
            let priority = args.priority.or(args.rt.then_some(RT_PRIORITY));
            balbot_harness::hil::Hil::start(kind, &args.scenario, &args.out, args.bitrate, &args.hil_fault, priority)
        })
        .transpose()
        .context("--hil")?;
    let spec = LaunchSpec {
        plant_program: hil.as_ref().map_or_else(PlantProgram::default, |h| PlantProgram {
            binary: balbot_harness::hil::ADAPTER,
            extra_args: h.adapter_args(),
        }),
        scenario: args.scenario.clone(),
        instance: args.instance,
        rate_hz: args.rate,
        duration_s: args.duration,
        wait: args.wait,
        lockstep: args.lockstep,
        apply: args.apply,
        deadline_frac: args.deadline_frac,
        out: args.out.clone(),
        priority: args.priority.or(args.rt.then_some(RT_PRIORITY)),
        plant_cpu: args.rt.then_some(0),
        controller_cpu: args.rt.then_some(1),
        respawn: args.respawn,
        safety: balbot::launch::Safety {
            fall_limit_rad: args.fall_limit,
            watchdog_periods: args.watchdog_periods,
            resume_after: args.resume_after,
        },
    };
    std::fs::create_dir_all(&spec.out).with_context(|| format!("creating {}", spec.out.display()))?;
    let stop = balbot_runtime::realtime::termination_flag().context("installing signal handlers")?;
    let recorder = args
        .record
        .as_ref()
        .map(|file| balbot::recorder::Recorder::start(file, &args.scenario, args.rate, &spec.instance))
        .transpose()?;
    let outcome = balbot::supervisor::supervise(&spec, &names, scenario.ticks(), scenario.spec.control_period_s, &stop);
    if let Some(recorder) = recorder {
        recorder.finish()?;
    }
    let outcome = outcome?;
    let merged = balbot::merge::merge(&spec.out, outcome.plant_sessions, outcome.controller_sessions)?;
    if let Some(hil) = hil {
        let said = hil.finish(&spec.out.join(balbot_files::files::TRAJECTORY_CSV))?;
        balbot_runtime::tell!("{}", said.trim_end());
    }
    let text = report::build(&scenario, &args.out, &outcome, &merged)?;
    std::fs::write(args.out.join(report::REPORT_TXT), &text).context("writing report.txt")?;
    balbot_runtime::say!("{text}");
    balbot_runtime::say!("wrote {}", args.out.display());
    if let Some(why) = outcome.failure {
        balbot_runtime::tell!("balbot: error: {why}");
        std::process::exit(outcome.exit.code());
    }
    let plant = balbot_files::files::PlantStatsFile::read(&args.out.join(balbot_files::files::STATS_TOML));
    let controller =
        balbot_controller::output::ControllerStatsFile::read(&args.out.join(balbot_controller::output::STATS_TOML));
    let intruder_states = controller.map_or(0, |c| c.stats.intruder_states);
    if let Some((exit, why)) = plant.ok().and_then(|p| run_verdict(&p.stats, intruder_states)) {
        balbot_runtime::tell!("balbot: error: {why}");
        std::process::exit(exit.code());
    }
    Ok(())
}

use balbot_harness::exit::Exit;

/// The exit status and its reason for a run whose processes all did their
/// job, from what the plant counted; None: the run went well.
fn run_verdict(stats: &balbot_plant::process::PlantStats, intruder_states: u64) -> Option<(Exit, String)> {
    let c = &stats.counters;
    if c.intruder_torques > 0 {
        let n = c.intruder_torques;
        return Some((
            Exit::Intruder,
            format!("{n} torque samples came from a foreign publisher (never applied; see report.txt)"),
        ));
    }
    if intruder_states > 0 {
        return Some((
            Exit::Intruder,
            format!("{intruder_states} states came from a foreign publisher (never answered; see report.txt)"),
        ));
    }
    if c.fallen_ticks > 0 {
        return Some((Exit::Fell, format!("the robot fell ({} ticks beyond the fall limit)", c.fallen_ticks)));
    }
    if let Some(first) = stats.first_drive_fault_tick {
        return Some((
            Exit::DriveFault,
            format!(
                "the drives were in fault for {} ticks from tick {first} (no torque; the adapter's messages say why)",
                stats.drive_fault_ticks
            ),
        ));
    }
    if c.safe_mode_entries > c.safe_mode_exits {
        return Some((Exit::EndedSafe, "the run ended in safe mode (no valid torque at its end)".to_string()));
    }
    None
}
