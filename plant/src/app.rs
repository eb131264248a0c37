//! The plant process's shell, shared by the simulator binary and every
//! hardware adapter: parse the command line, validate, set up real time, run
//! the loop of [`crate::process`] over the given backend, write what it
//! recorded (through the given [`Recorder`]). An adapter's `main` is one
//! call to [`main_with`].

use crate::cli::{PlantArgs, ResumeArg, SafeActionArg};
use crate::output;
use crate::process::{PlantConfig, PlantLoop, DEFAULT_APPLY_MARGIN_NS, DEFAULT_SPIN_MARGIN_NS};
use crate::timeline::Header;
use crate::writers::{Recorder, RunInfo};
use anyhow::{bail, Context, Result};
use balbot_core::plant::tick::TickConfig;
use balbot_core::plant::watchdog::{Resume, SafeAction, WatchdogConfig};
use balbot_hardware::Backend;
use balbot_model::Scenario;
use balbot_runtime::realtime::{rss_kb, termination_flag};
use balbot_runtime::WaitMode;
use balbot_wire::exit::Exit;
use balbot_wire::services::ServiceNames;
use clap::Parser;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Run a plant process with the backend `make` builds from the scenario,
/// its records kept by `recorder`. Exit code 0 on success, 6 when another
/// process holds the state slot, 2 with a message naming what was wrong otherwise.
pub fn main_with<B: Backend>(
    program: &str,
    recorder: &dyn Recorder,
    make: impl FnOnce(&Scenario) -> Result<B>,
) -> std::process::ExitCode {
    balbot_runtime::say::guard_std_streams();
    match run(program, PlantArgs::parse(), recorder, make) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            balbot_runtime::tell!("{program}: error: {e:#}");
            exit_code(&e).into()
        }
    }
}

/// The exit status for the error that ended a plant process: a held state
/// slot is worth a retry ([`Exit::SlotHeld`]); anything else is set-up
/// ([`Exit::BadInput`]). For an adapter with its own `main` (its own
/// options around [`PlantArgs`]).
pub fn exit_code(e: &anyhow::Error) -> Exit {
    use crate::process::PlantError;
    use balbot_wire::ports::PortError;
    let port = e.chain().find_map(|c| match c.downcast_ref::<PlantError>() {
        Some(PlantError::Ports(p)) => Some(p),
        _ => c.downcast_ref::<PortError>(),
    });
    port.map_or(Exit::BadInput, PortError::exit)
}

/// Microseconds (validated by the parser) to nanoseconds.
fn micros(us: f64) -> u64 {
    (us * 1e3) as u64
}

/// Everything the loop needs, validated, before any shared memory exists
/// (the values' own ranges are the parsers' in `cli.rs`).
pub fn config(args: &PlantArgs, scenario: &Scenario) -> Result<PlantConfig> {
    let period_ns = scenario.period_ns();
    let apply_margin_ns = match args.apply_margin_us {
        Some(us) => micros(us),
        None => DEFAULT_APPLY_MARGIN_NS.min(period_ns / 20),
    };
    if apply_margin_ns >= period_ns {
        bail!("--apply-margin-us must be shorter than the period ({} us)", period_ns / 1000);
    }
    Ok(PlantConfig {
        names: ServiceNames::new(&args.instance)?,
        tick: TickConfig {
            period_ns,
            ticks: scenario.ticks(),
            deadline_ns: (period_ns as f64 * args.deadline_frac) as u64,
            apply: args.apply.unwrap_or(scenario.apply()),
            apply_margin_ns,
            lockstep: args.lockstep,
            fall_limit_rad: args.fall_limit,
            watchdog: watchdog_config(args),
            command_limit_nm: scenario.command_limit_nm(),
        },
        wait: args.wait,
        spin_margin_ns: match args.spin_margin_us {
            Some(us) => micros(us),
            None => DEFAULT_SPIN_MARGIN_NS.min(period_ns / 4),
        },
        startup_timeout_ns: (args.startup_timeout * 1e9) as u64,
        pair: args.pair.into(),
    })
}

/// The whole plant process for already parsed arguments.
pub fn run<B: Backend>(
    program: &str,
    args: PlantArgs,
    recorder: &dyn Recorder,
    make: impl FnOnce(&Scenario) -> Result<B>,
) -> Result<()> {
    let (scenario, cfg) = setup(&args)?;
    let backend = make(&scenario)?;
    run_with(program, &args, &scenario, cfg, recorder, backend)
}

/// The scenario and the loop settings of `args`, validated before any shared
/// memory exists.
pub fn setup(args: &PlantArgs) -> Result<(Scenario, PlantConfig)> {
    let scenario = Scenario::load(&args.scenario)?.with_overrides(args.rate, args.duration)?;
    let cfg = config(args, &scenario)?;
    Ok((scenario, cfg))
}

/// Run the loop over `backend` with `cfg`, then write what it recorded.
pub fn run_with<B: Backend>(
    program: &str,
    args: &PlantArgs,
    scenario: &Scenario,
    cfg: PlantConfig,
    recorder: &dyn Recorder,
    backend: B,
) -> Result<()> {
    let stop = termination_flag().context("installing signal handlers")?;
    let rearm = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGUSR1, Arc::clone(&rearm)).context("installing SIGUSR1")?;

    let run = RunInfo {
        program,
        scenario,
        timeline: Header { scenario: scenario.spec.name.clone(), period_ns: cfg.tick.period_ns, tick: cfg.tick },
        per_tick: !args.no_trajectory,
    };
    let mut sinks = recorder
        .sinks(&run, &args.out)
        .with_context(|| format!("opening the record files in {}", args.out.display()))?;
    sinks.stats = balbot_runtime::stats::stats_sink(&cfg.names, balbot_wire::stats_role::PLANT)
        .context("starting the stats writer")?;
    // After the loop and its rings exist, so mlockall faults them in now.
    let mut plant = PlantLoop::new(cfg, backend, sinks)?;
    let rt = args.rt.apply(program, args.wait == WaitMode::Spin);
    plant.set_rearm_flag(rearm);
    plant.stats.rss_start_kb = rss_kb();
    let result = plant.run(&stop);
    plant.stats.rss_end_kb = rss_kb();

    // Whatever happened, keep what was recorded.
    let record_error = plant.finish_records();
    output::write_all(&args.out, &plant.stats, &plant.latency, &rt.describe())
        .with_context(|| format!("writing results to {}", args.out.display()))?;
    result?;
    if let Some(e) = record_error {
        bail!("the record files in {} are incomplete: {e}", args.out.display());
    }
    let s = &plant.stats.counters;
    balbot_runtime::tell!(
        "{program}: {} states, {} answered in time, {} deadline misses, {} skipped, {} seq gaps, {} records dropped ({})",
        s.states_published,
        s.answered_in_time,
        s.deadline_misses,
        s.skipped_ticks,
        s.seq_gaps,
        s.dropped_records,
        rt.describe()
    );
    Ok(())
}

fn watchdog_config(args: &PlantArgs) -> WatchdogConfig {
    let action = match args.safe_action {
        SafeActionArg::Zero => SafeAction::Zero,
        SafeActionArg::Damping => SafeAction::Damping { gain_nm_s: args.damping_gain },
    };
    let resume = match args.resume {
        ResumeArg::Auto => Resume::Auto { good_commands: args.resume_after },
        ResumeArg::Latched => Resume::Latched,
    };
    WatchdogConfig { timeout_periods: args.watchdog_periods, action, resume }
}
