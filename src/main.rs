//! `balbot`: the user's command line.

use anyhow::{Context, Result};
use balbot::launch::LaunchSpec;
use balbot::{offline, plot, report};
use balbot_model::{builtin, ApplyMode, Scenario};
use balbot_plant::Summary;
use balbot_records::trajectory;
use balbot_runtime::{arg, WaitMode};
use balbot_wire::services::{ServiceNames, DEFAULT_INSTANCE};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(name = "balbot", version, about = "Real-time control for two-wheeled balancing robots")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario offline, in one process, faster than real time.
    Sim {
        /// A built-in scenario name (see `balbot scenarios`) or a TOML file.
        scenario: String,
        /// Run length [s] (overrides the scenario's duration).
        #[arg(long, allow_negative_numbers = true)]
        duration: Option<f64>,
        /// When the torque is applied (overrides the scenario's `plant.apply`).
        #[arg(long)]
        apply: Option<ApplyMode>,
        /// Where to write trajectory.csv, e_alpha.png, e_eta1.png, path.png (with [motion]), summary.toml.
        #[arg(long, default_value = "out/sim")]
        out: PathBuf,
        /// Re-run a recorded run's `plant-timeline.csv` (its times, misses,
        /// skips) instead of lockstep; compares with the trajectory.csv and
        /// plant-stats.toml beside it. Exit 1 when they differ.
        #[arg(long, conflicts_with_all = ["duration", "apply"])]
        timeline: Option<PathBuf>,
    },
    /// Run plant and controller as two processes over iceoryx2, in real time.
    Run(RunArgs),
    /// Is the nonlinear law worth it? The paper's law and the LQR baseline
    /// through a matrix of references, robots and model mismatch, offline;
    /// writes report.md, cells.csv and PNG plots.
    Evaluate {
        /// A smaller matrix (fewer tilts, mismatches and random draws).
        #[arg(long)]
        quick: bool,
        /// Where to write the report.
        #[arg(long, default_value = "out/evaluate")]
        out: PathBuf,
        /// Worker threads (0: one per core).
        #[arg(long, default_value_t = 0)]
        jobs: usize,
    },
    /// Draw the PNG panels (e_α, e_η1, the path) from a trajectory.csv or an MCAP recording.
    Plot {
        /// `trajectory.csv` or a `.mcap` recording.
        file: PathBuf,
        /// Where to write the PNGs.
        #[arg(long, default_value = "out/plot")]
        out: PathBuf,
    },
    /// Does the loop notice who watches it? Runs alone and watched (recorder, Foxglove, monitor), side by side.
    BenchObservers {
        #[arg(long, default_value_t = 3)]
        rounds: usize,
        /// Length of each run [s].
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
        #[arg(long, default_value = "paper-fig3")]
        scenario: String,
        /// Run both sides with `balbot run --rt` (SCHED_FIFO, pinned), as a robot would.
        #[arg(long)]
        rt: bool,
        #[arg(long, default_value = "out/bench-observers")]
        out: PathBuf,
    },
    /// What the Zenoh bridge costs the loop (A/B) and a remote command's latency over loopback.
    BenchBridge {
        #[arg(long, default_value_t = 3)]
        rounds: usize,
        /// Length of each run [s].
        #[arg(long, default_value_t = 10.0)]
        duration: f64,
        #[arg(long, default_value = "out/bench-bridge")]
        out: PathBuf,
    },
    /// Does a notification flood cost the loop? A 1 kHz run alone and with its wake-up events flooded, side by side.
    BenchFlood {
        /// Length of each run [s].
        #[arg(long, default_value_t = 5.0, value_parser = balbot_runtime::arg::seconds)]
        duration: f64,
        #[arg(long, default_value = "out/bench-flood")]
        out: PathBuf,
    },
    /// The CAN bus budget: the ODrive adapter on its simulated bus at 250 Hz to
    /// 2 kHz, 1 Mbit/s and 500 kbit/s (frames per tick, bus load, on time, round trip).
    BenchBus {
        /// Length of each cell [s].
        #[arg(long, default_value_t = 5.0, value_parser = balbot_runtime::arg::seconds)]
        duration: f64,
        #[arg(long, default_value = "out/bench-bus")]
        out: PathBuf,
    },
    /// The operator's stop: the robot stops (shaped) and holds, whoever
    /// commands it; the commander that drove is no longer obeyed.
    Stop {
        /// Robot instance to stop.
        #[arg(long, default_value = balbot_wire::services::DEFAULT_INSTANCE)]
        instance: String,
        #[command(flatten)]
        zenoh: balbot::source::ZenohArgs,
    },
    /// Watch a running robot: a terminal UI, or --once for a plain-text snapshot.
    Monitor(balbot::monitor::MonitorArgs),
    /// Put a robot on Zenoh: telemetry out, commands in (authenticated), for tools on other machines.
    Bridge(balbot::bridge::BridgeArgs),
    /// Record a running robot's states, torques and commands to an MCAP file.
    Record {
        /// The MCAP file to write.
        file: PathBuf,
        /// Robot instance to record.
        #[arg(long, default_value = balbot_wire::services::DEFAULT_INSTANCE)]
        instance: String,
        /// The scenario the robot runs (recorded as metadata, for replay).
        #[arg(long)]
        scenario: Option<String>,
        /// Overwrite FILE if it exists.
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        zenoh: balbot::source::ZenohArgs,
    },
    /// Re-run a controller on a recording's states and compare its torques with the recorded ones.
    Replay {
        /// The MCAP file (from `balbot run --record` or `balbot record --scenario`).
        file: PathBuf,
        /// Another controller binary to replay against (default: balbot-controller beside this binary).
        #[arg(long)]
        controller: Option<PathBuf>,
        /// Accept a file cut short (a recorder killed mid-run): replay up to its last chunk.
        #[arg(long)]
        lenient: bool,
        /// Instead of comparing: play the recorded states and torques onto
        /// robot --instance's services at the recorded rate.
        #[arg(long)]
        publish: bool,
        /// With --publish: the robot instance to play onto.
        #[arg(long, default_value = balbot_wire::services::DEFAULT_INSTANCE)]
        instance: String,
        /// With --publish: how much faster than recorded.
        #[arg(long, default_value_t = 1.0, value_parser = arg::positive)]
        speed: f64,
    },
    /// Command a running robot: teleop from the terminal, or --script FILE.
    Drive(balbot::drive::DriveArgs),
    /// A long two-process run judged on memory, lost samples and safe-mode entries.
    Soak {
        /// Length of the soak [min].
        #[arg(long, default_value_t = 10.0, value_parser = arg::positive)]
        minutes: f64,
        /// Tick rate [Hz].
        #[arg(long, default_value_t = 1000.0)]
        rate: f64,
        /// Scenario to run.
        #[arg(long, default_value = builtin::DEFAULT_SCENARIO)]
        scenario: String,
        /// When the plant applies the torque (overrides the scenario's).
        #[arg(long)]
        apply: Option<ApplyMode>,
        /// How both processes wait for each other: event or spin.
        #[arg(long, default_value = "event")]
        wait: WaitMode,
        #[arg(long, default_value = "out/soak")]
        out: PathBuf,
    },
    /// Check that a plant-replacing process (a hardware adapter) keeps the contract.
    CheckPlant {
        /// Private robot instance for the check (passed to the plant as
        /// BALBOT_INSTANCE); default `check-<pid>`, so checks run side by side.
        #[arg(long)]
        instance: Option<String>,
        /// The controller's scenario.
        #[arg(long, default_value = builtin::DEFAULT_SCENARIO)]
        scenario: String,
        /// How long to serve the plant normally before the other phases [s].
        #[arg(long, default_value_t = 3.0, value_parser = arg::seconds)]
        duration: f64,
        /// The plant's watchdog setting [periods].
        #[arg(long, default_value_t = 3)]
        watchdog_periods: u64,
        /// The plant's resume setting [good commands].
        #[arg(long, default_value_t = 3)]
        resume_after: u64,
        /// The plant's fall limit: FALLEN must be set exactly beyond it [rad].
        #[arg(long, default_value_t = balbot_model::DEFAULT_FALL_LIMIT_RAD, value_parser = arg::angle)]
        fall_limit: f64,
        /// The drive's peak torque [N m] (default: the scenario robot's).
        #[arg(long, value_parser = arg::positive)]
        peak_torque: Option<f64>,
        /// Where to write the plant's log.
        #[arg(long, default_value = "out/check-plant.log")]
        log: PathBuf,
        /// Check balbot's own adapter for this hardware, against its
        /// simulator (`odrive`: balbot-odrive on balbot-odrive-sim), instead
        /// of a command.
        #[arg(long, conflicts_with = "command")]
        hil: Option<balbot::hil::HilKind>,
        /// The plant command and its arguments (after --).
        #[arg(last = true, required_unless_present = "hil")]
        command: Vec<String>,
    },
    /// The latency benchmark: balbot beside its floors, written to DIR/report.md.
    Bench {
        /// CI smoke run (well under a minute).
        #[arg(long, conflicts_with = "full")]
        quick: bool,
        /// The real measurement (the default).
        #[arg(long)]
        full: bool,
        /// Seconds per measurement, overriding --quick/--full.
        #[arg(long, value_parser = arg::seconds)]
        duration: Option<f64>,
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
    },
    /// List the built-in scenarios, or show one's robot and drive limits.
    Scenarios {
        /// A built-in scenario name or a TOML file: print its robot's
        /// parameters, drive and sensor limits, and the plant settings.
        #[arg(long)]
        show: Option<String>,
    },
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
    hil: Option<balbot::hil::HilKind>,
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
    #[arg(long, default_value_t = balbot_hardware::tick::DEFAULT_DEADLINE_FRAC, value_parser = arg::share)]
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

/// `--rt`: SCHED_FIFO priority for both loops.
const RT_PRIORITY: u8 = 80;

fn evaluate(quick: bool, out: &Path, jobs: usize) -> Result<()> {
    let ev = balbot::evaluate::evaluate(quick, jobs)?;
    let files = balbot::evaluate::report::write(out, &ev)?;
    balbot_runtime::tell!(
        "balbot evaluate: {} cells in {:.1} s on {} threads; wrote {} in {}",
        ev.outcomes.len(),
        ev.elapsed_s,
        ev.threads,
        files.join(", "),
        out.display()
    );
    Ok(())
}

fn main() -> std::process::ExitCode {
    balbot_runtime::say::guard_std_streams();
    match run(Cli::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<balbot::retime::Differs>().is_some() => {
            balbot_runtime::tell!("balbot: {e:#}");
            std::process::ExitCode::from(1)
        }
        Err(e) => {
            balbot_runtime::tell!("balbot: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Sim { scenario, timeline: Some(timeline), out, .. } => retime(&scenario, &timeline, &out),
        Command::Sim { scenario, duration, apply, out, timeline: None } => sim(&scenario, duration, apply, &out),
        Command::Run(args) => run_two_processes(args),
        Command::Stop { instance, zenoh } if zenoh.zenoh.is_some() => {
            let via = balbot::stop::stop_remote(&instance, &zenoh)?;
            balbot_runtime::say!("balbot stop: robot `{instance}` stops and holds (through its bridge at {via})");
            Ok(())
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
        Command::Evaluate { quick, out, jobs } => evaluate(quick, &out, jobs),
        Command::Record { file, instance, scenario, force, zenoh } => {
            refuse_overwrite(&file, force)?;
            record(&file, &instance, scenario.as_deref(), &zenoh)
        }
        Command::Replay { file, publish: true, instance, speed, lenient, .. } => {
            let n = balbot::replay::publish(&file, &instance, speed, lenient)?;
            balbot_runtime::tell!("balbot replay: {n} samples published on robot `{instance}`");
            Ok(())
        }
        Command::Replay { file, controller, lenient, .. } => replay(&file, controller.as_deref(), lenient),
        Command::Drive(args) => balbot::drive::run(&args),
        Command::Monitor(args) => balbot::monitor::run(&args),
        Command::Bridge(args) => balbot::bridge::run(&args),
        Command::Plot { file, out } => plot_file(&file, &out),
        Command::BenchBridge { rounds, duration, out } => {
            balbot_runtime::say!("{}", balbot_bench::bridge::bench(rounds.max(1), duration, &out)?);
            Ok(())
        }
        Command::BenchObservers { rounds, duration, scenario, rt, out } => {
            balbot_runtime::say!("{}", balbot_bench::observers::bench(rounds.max(1), duration, &scenario, rt, &out)?);
            Ok(())
        }
        Command::BenchFlood { duration, out } => {
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let result = balbot_bench::flood::measure(&out, &format!("flood{}", std::process::id()), duration)?;
            balbot_runtime::say!("{}", balbot_bench::flood::render(&result));
            Ok(())
        }
        Command::BenchBus { duration, out } => {
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            let result = balbot_bench::bus::measure(&out, &format!("bus{}", std::process::id()), duration)?;
            balbot_runtime::say!("{}", balbot_bench::bus::render(&result));
            Ok(())
        }
        Command::Bench { quick, full: _, duration, out } => {
            let mut spec = if quick {
                balbot_bench::suite::SuiteSpec::quick(out)
            } else {
                balbot_bench::suite::SuiteSpec::full(out)
            };
            if let Some(d) = duration {
                spec.duration_s = d;
            }
            let report = balbot_bench::suite::run(&spec)?;
            balbot_runtime::say!("wrote {}", report.display());
            Ok(())
        }
        Command::CheckPlant {
            instance,
            scenario,
            duration,
            watchdog_periods,
            resume_after,
            fall_limit,
            peak_torque,
            log,
            hil,
            command,
        } => {
            if duration < 0.5 {
                anyhow::bail!("--duration must be at least 0.5 s, got {duration}");
            }
            if let Some(dir) = log.parent() {
                std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
            }
            // With --hil, the adapter on its simulator (stopped when this ends).
            let hil = hil
                .map(|kind| {
                    let dir = log.with_extension("hil");
                    balbot::hil::Hil::start(kind, &scenario, &dir, 1_000_000, &[])
                })
                .transpose()
                .context("--hil")?;
            let command = match &hil {
                Some(h) => h.command(&scenario)?,
                None => command,
            };
            let spec = balbot::check_plant::CheckSpec {
                instance: instance.unwrap_or_else(|| format!("check-{}", std::process::id())),
                scenario,
                duration_s: duration,
                watchdog_periods,
                resume_after,
                fall_limit_rad: fall_limit,
                peak_torque_nm: peak_torque,
                log,
                command,
            };
            let checks = balbot::check_plant::check_plant(&spec)?;
            if let Some(h) = hil {
                let _ = h.finish(&spec.log.with_extension("robot.csv"));
            }
            balbot_runtime::say_raw!("{}", balbot::check_plant::render(&checks));
            if checks.iter().any(|c| !c.passed) {
                anyhow::bail!("the plant does not conform (its log: {})", spec.log.display());
            }
            Ok(())
        }
        Command::Soak { minutes, rate, scenario, apply, wait, out } => {
            let spec = balbot_bench::soak::SoakSpec { minutes, rate_hz: rate, scenario, apply, wait, out };
            let v = balbot_bench::soak::run(&spec)?;
            balbot_runtime::say!("{}", v.text);
            if !v.passed {
                anyhow::bail!("soak failed");
            }
            Ok(())
        }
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
    }
}

fn sim(name: &str, duration: Option<f64>, apply: Option<ApplyMode>, out: &Path) -> Result<()> {
    let mut scenario = Scenario::load(name)?.with_overrides(None, duration)?;
    if let Some(a) = apply {
        scenario.spec.plant.apply = a;
    }
    let rows = offline::simulate(&scenario)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    trajectory::write_csv(&out.join("trajectory.csv"), &rows).context("writing trajectory.csv")?;
    let summary = Summary::of(&scenario, &rows);
    std::fs::write(out.join("summary.toml"), toml::to_string(&summary)?).context("writing summary.toml")?;
    plot::panels(out, scenario.name(), &rows)?;
    balbot_runtime::say!("{summary}");
    balbot_runtime::say!("wrote {}", out.display());
    Ok(())
}

/// `balbot sim --timeline`: replay, write, compare with the run beside it.
fn retime(name: &str, file: &Path, out: &Path) -> Result<()> {
    let shown = file.display().to_string();
    let timeline = balbot_records::timeline::read(file)?;
    let scenario = balbot::retime::scenario_of(Scenario::load(name)?, &timeline, &shown)?;
    let run = balbot::retime::replay(&scenario, &timeline, &shown)?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let replayed = out.join("trajectory.csv");
    trajectory::write_csv(&replayed, &run.rows).context("writing trajectory.csv")?;
    let c = &run.plant;
    balbot_runtime::say!(
        "replayed {} cues: {} states, {} answered in time, {} misses, {} skipped, {} safe-mode entries",
        timeline.cues.len(),
        c.states_published,
        c.answered_in_time,
        c.deadline_misses,
        c.skipped_ticks,
        c.safe_mode_entries
    );
    let dir = file.parent().unwrap_or(Path::new("."));
    let verdict = balbot::retime::compare(dir, &replayed, &run.plant)?;
    balbot_runtime::say!("{verdict}");
    balbot_runtime::say!("wrote {}", out.display());
    verdict.into_result()
}

type RecorderThread = (
    PathBuf,
    std::sync::Arc<std::sync::atomic::AtomicBool>,
    std::thread::JoinHandle<Result<balbot::record::recorder::RecordStats>>,
);

/// `run --record`: a recorder thread subscribed before the plant starts
/// (it catches tick 0), ending at the plant's final state or when told.
fn start_recorder(file: &Path, scenario: &Scenario, name: &str, instance: &str) -> Result<RecorderThread> {
    let done = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let meta = balbot::record::recorder::run_metadata(Some(scenario), Some(name), instance);
    let (tx, rx) = std::sync::mpsc::channel();
    let (f, i, d) = (file.to_path_buf(), instance.to_string(), std::sync::Arc::clone(&done));
    let handle = std::thread::spawn(move || {
        let mut source = balbot::source::Source::attach("recorder", &i, &balbot::source::ZenohArgs::default())?;
        balbot::record::recorder::record(&f, &mut source, meta, &d, || {
            let _ = tx.send(());
        })
    });
    if rx.recv().is_err() {
        // The thread ended before subscribing: its error says why.
        let err = handle.join().map_err(|_| anyhow::anyhow!("the recorder thread panicked"))?.err();
        anyhow::bail!(
            "--record {}: {}",
            file.display(),
            err.map_or("the recorder stopped".to_string(), |e| format!("{e:#}"))
        );
    }
    Ok((file.to_path_buf(), done, handle))
}

/// Most restarts `--respawn` may allow.
const MAX_RESPAWN: u32 = 100;

fn plot_file(file: &Path, out: &Path) -> Result<()> {
    let rows = if file.extension().is_some_and(|e| e == "mcap") {
        let rec = balbot::record::reader::read(file, true)?;
        if rec.truncated {
            balbot_runtime::tell!(
                "balbot plot: warning: {} was cut short (no footer); plotting it up to its last complete chunk",
                file.display()
            );
        }
        rec.rows()
    } else {
        trajectory::read_csv(file).with_context(|| format!("reading {}", file.display()))?
    };
    if rows.is_empty() {
        anyhow::bail!("{}: no rows to plot", file.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let name = file.file_stem().map_or("run".to_string(), |s| s.to_string_lossy().to_string());
    let drawn = plot::panels(out, &name, &rows)?;
    if drawn.is_empty() {
        anyhow::bail!(
            "{}: {} rows, but nothing to draw (no closed-loop e_alpha, no reference path)",
            file.display(),
            rows.len()
        );
    }
    balbot_runtime::say!("wrote {} to {}", drawn.join(", "), out.display());
    Ok(())
}

/// A recording is a run's only copy: an existing file is kept unless told.
fn refuse_overwrite(file: &Path, force: bool) -> Result<()> {
    if file.exists() && !force {
        anyhow::bail!("{} exists: give --force to overwrite it", file.display());
    }
    Ok(())
}

fn record(file: &Path, instance: &str, scenario: Option<&str>, zenoh: &balbot::source::ZenohArgs) -> Result<()> {
    let loaded = scenario.map(Scenario::load).transpose()?;
    let stop = balbot_runtime::realtime::termination_flag().context("installing signal handlers")?;
    let mut meta = balbot::record::recorder::run_metadata(loaded.as_ref(), scenario, instance);
    let mut source = balbot::source::Source::attach("recorder", instance, zenoh)?;
    if let Some(endpoint) = &zenoh.zenoh {
        meta.metadata.insert("source".to_string(), format!("zenoh {endpoint} (the bridge's telemetry rate)"));
    }
    let s = balbot::record::recorder::record(file, &mut source, meta, &stop, || {
        balbot_runtime::tell!(
            "balbot record: recording robot `{instance}` from {} to {} (Ctrl-C ends it)",
            source_name(zenoh),
            file.display()
        )
    })?;
    report_recording(file, &s);
    Ok(())
}

fn source_name(zenoh: &balbot::source::ZenohArgs) -> String {
    zenoh.zenoh.as_ref().map_or("this machine".to_string(), |e| format!("its bridge at {e}"))
}

fn report_recording(file: &Path, s: &balbot::record::recorder::RecordStats) {
    balbot_runtime::tell!(
        "balbot record: {} states, {} torques, {} commands, {} stats to {}; {} state(s) lost{}",
        s.states,
        s.torques,
        s.commands,
        s.stats,
        file.display(),
        s.lost_states,
        if s.lost_states > 0 { " (the recorder fell behind: its subscriber overflowed)" } else { "" }
    );
}

fn replay(file: &Path, controller: Option<&Path>, lenient: bool) -> Result<()> {
    let o = balbot::replay::replay(file, controller, lenient)?;
    let sessions = match o.sessions {
        0 => String::new(),
        n => format!(" ({n} session restart(s) where the recorded controller restarted on its own)"),
    };
    balbot_runtime::say!("torques: {} compared, {} differ{sessions}", o.compared, o.differ);
    if let Some(first) = &o.first {
        balbot_runtime::say!("first difference: {first}");
    }
    if o.differ > 0 || o.compared == 0 {
        std::process::exit(1);
    }
    Ok(())
}

fn run_two_processes(args: RunArgs) -> Result<()> {
    // Validate everything before any process or shared memory exists.
    let mut scenario = Scenario::load(&args.scenario)?.with_overrides(args.rate, args.duration)?;
    if scenario.spec.controller.is_none() {
        anyhow::bail!("{}: open-loop scenario: `balbot run` needs a controller (use `balbot sim`)", scenario.origin);
    }
    if let Some(a) = args.apply {
        scenario.spec.plant.apply = a;
    }
    let names = ServiceNames::new(&args.instance)?;
    if let Some(file) = &args.record {
        refuse_overwrite(file, args.force)?;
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
        .map(|kind| balbot::hil::Hil::start(kind, &args.scenario, &args.out, args.bitrate, &args.hil_fault))
        .transpose()
        .context("--hil")?;
    let spec = LaunchSpec {
        plant_program: hil.as_ref().map(|h| h.plant_program()).unwrap_or_default(),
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
    let recorder =
        args.record.as_ref().map(|file| start_recorder(file, &scenario, &args.scenario, &spec.instance)).transpose()?;
    let outcome = balbot::supervisor::supervise(&spec, &names, scenario.ticks(), scenario.spec.control_period_s, &stop);
    if let Some((file, done, handle)) = recorder {
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        let stats = handle.join().map_err(|_| anyhow::anyhow!("the recorder thread panicked"))??;
        report_recording(&file, &stats);
    }
    let outcome = outcome?;
    let merged = balbot::merge::merge(&spec.out, outcome.plant_sessions, outcome.controller_sessions)?;
    if let Some(hil) = hil {
        let said = hil.finish(&spec.out.join(balbot_records::files::TRAJECTORY_CSV))?;
        balbot_runtime::tell!("{}", said.trim_end());
    }
    let text = report::build(&scenario, &args.out, &outcome, &merged)?;
    std::fs::write(args.out.join(report::REPORT_TXT), &text).context("writing report.txt")?;
    balbot_runtime::say!("{text}");
    balbot_runtime::say!("wrote {}", args.out.display());
    if let Some(why) = outcome.failure {
        balbot_runtime::tell!("balbot: error: {why}");
        std::process::exit(i32::from(outcome.exit_code));
    }
    let plant = balbot_records::files::PlantStatsFile::read(&args.out.join(balbot_records::files::STATS_TOML));
    let controller =
        balbot_controller::output::ControllerStatsFile::read(&args.out.join(balbot_controller::output::STATS_TOML));
    let intruder_states = controller.map_or(0, |c| c.stats.intruder_states);
    if let Some((code, why)) = plant.ok().and_then(|p| run_verdict(&p.stats, intruder_states)) {
        balbot_runtime::tell!("balbot: error: {why}");
        std::process::exit(code);
    }
    Ok(())
}

use balbot_harness::exit::{
    DRIVE_FAULT as EXIT_DRIVE_FAULT, ENDED_SAFE as EXIT_ENDED_SAFE, FELL as EXIT_FELL, INTRUDER as EXIT_INTRUDER,
};

/// The exit status and its reason for a run whose processes all did their
/// job, from what the plant counted; None: the run went well.
fn run_verdict(stats: &balbot_hardware::process::PlantStats, intruder_states: u64) -> Option<(i32, String)> {
    let c = &stats.counters;
    if c.intruder_torques > 0 {
        let n = c.intruder_torques;
        return Some((
            EXIT_INTRUDER,
            format!("{n} torque samples came from a foreign publisher (never applied; see report.txt)"),
        ));
    }
    if intruder_states > 0 {
        return Some((
            EXIT_INTRUDER,
            format!("{intruder_states} states came from a foreign publisher (never answered; see report.txt)"),
        ));
    }
    if c.fallen_ticks > 0 {
        return Some((EXIT_FELL, format!("the robot fell ({} ticks beyond the fall limit)", c.fallen_ticks)));
    }
    if let Some(first) = stats.first_drive_fault_tick {
        return Some((
            EXIT_DRIVE_FAULT,
            format!(
                "the drives were in fault for {} ticks from tick {first} (no torque; the adapter's messages say why)",
                stats.drive_fault_ticks
            ),
        ));
    }
    if c.safe_mode_entries > c.safe_mode_exits {
        return Some((EXIT_ENDED_SAFE, "the run ended in safe mode (no valid torque at its end)".to_string()));
    }
    None
}
