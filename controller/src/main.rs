//! `balbot-controller`: the law as a process. Thin: parse, set up, run the
//! loop of `balbot_controller::process`, write its histograms.

use anyhow::{bail, Context, Result};
use balbot_controller::cli::ControllerArgs;
use balbot_controller::output;
use balbot_controller::process::{ControllerConfig, ControllerLoop};
use balbot_core::control::Controller;
use balbot_model::Scenario;
use balbot_runtime::realtime::{rss_kb, termination_flag};
use balbot_runtime::WaitMode;
use balbot_wire::exit::Exit;
use balbot_wire::services::ServiceNames;
use clap::Parser;

fn main() -> std::process::ExitCode {
    balbot_runtime::say::guard_std_streams();
    match run(ControllerArgs::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            balbot_runtime::tell!("balbot-controller: error: {e:#}");
            exit_code(&e).into()
        }
    }
}

/// A held torque slot is worth a retry; anything else is set-up.
fn exit_code(e: &anyhow::Error) -> Exit {
    use balbot_controller::process::ControllerError;
    use balbot_wire::ports::PortError;
    let port = e.chain().find_map(|c| match c.downcast_ref::<ControllerError>() {
        Some(ControllerError::Ports(p)) => Some(p),
        _ => c.downcast_ref::<PortError>(),
    });
    port.map_or(Exit::BadInput, PortError::exit)
}

fn run(args: ControllerArgs) -> Result<()> {
    let scenario = Scenario::load(&args.scenario)?;
    let designed =
        Controller::for_scenario(&scenario).with_context(|| format!("{}: the controller", scenario.origin))?;
    let Some(controller) = designed else {
        bail!("{}: open-loop scenario: there is no controller to run", scenario.origin);
    };
    let names = ServiceNames::new(&args.instance)?;
    let stop = termination_flag().context("installing signal handlers")?;
    // The message writer first: it must not inherit the loop's real-time set-up.
    let events = output::event_sink("balbot-controller").context("starting the message writer")?;
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let timeline_csv = args.out.join(balbot_controller::timeline::TIMELINE_CSV);
    let timeline = balbot_controller::timeline::sink(&timeline_csv)
        .with_context(|| format!("starting the timeline writer ({})", timeline_csv.display()))?;
    // Before the ports exist: the plant starts its clock once our torque
    // publisher appears, so we must be ready by then.
    let rt = args.rt.apply("balbot-controller", args.wait == WaitMode::Spin);
    let cfg = ControllerConfig {
        names,
        wait: args.wait,
        spin_guard_frac: args.spin_guard.unwrap_or(if rt.throttled() { 0.5 } else { 0.0 }),
        exit_on_final: !args.keep_running,
        state_timeout_periods: args.state_timeout_periods,
        min_outage_ns: (args.state_timeout_min_ms * 1e6) as u64,
        fall_limit_rad: args.fall_limit,
        command_timeout_s: args.command_timeout,
        pair: args.pair.into(),
    };
    let stats = balbot_runtime::stats::stats_sink(&cfg.names, balbot_wire::stats_role::CONTROLLER)
        .context("starting the stats writer")?;
    let mut lp = ControllerLoop::new(cfg, controller, events)?.with_stats(stats).with_timeline(timeline);
    let consent = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGUSR1, std::sync::Arc::clone(&consent))
        .context("installing SIGUSR1")?;
    lp.set_consent_flag(consent);
    let stop_request = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGUSR2, std::sync::Arc::clone(&stop_request))
        .context("installing SIGUSR2")?;
    lp.set_stop_flag(stop_request);
    lp.stats.rss_start_kb = rss_kb();
    let result = lp.run(&stop);
    lp.stats.rss_end_kb = rss_kb();
    let record_error = lp.finish_records();
    output::write_all(&args.out, &lp.stats, &lp.latency, &rt.describe())
        .with_context(|| format!("writing results to {}", args.out.display()))?;
    result?;
    if let Some(e) = record_error {
        bail!("writing messages: {e}");
    }
    let s = &lp.stats;
    balbot_runtime::tell!(
        "balbot-controller: {} states, {} torques, {} seq gaps, {} rejected ({})",
        s.counters.states_received,
        s.counters.torques_published,
        s.counters.seq_gaps,
        s.counters.rejected_states,
        rt.describe()
    );
    Ok(())
}
