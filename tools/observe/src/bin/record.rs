//! `balbot-record` (`balbot record`, and `balbot run --record`'s recorder):
//! a running robot's states, torques and commands to an MCAP file.

use anyhow::Result;
use balbot_harness::zenoh_args::ZenohArgs;
use balbot_model::Scenario;
use balbot_observe::record::recorder::{self, RecordStats};
use clap::Parser;
use std::path::{Path, PathBuf};

#[derive(Parser)]
#[command(
    name = "balbot record",
    bin_name = "balbot record",
    version,
    about = "Record a running robot's states, torques and commands to an MCAP file"
)]
struct Cli {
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
    /// Print `ready` on stdout once subscribed (for `balbot run --record`,
    /// which starts the plant only then, so tick 0 is recorded).
    #[arg(long, hide = true)]
    ready_line: bool,
    /// The run's tick rate when it overrides the scenario's [Hz] (from
    /// `balbot run --rate`: the control period in the metadata is the run's).
    #[arg(long, hide = true, requires = "scenario")]
    rate: Option<f64>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    balbot_runtime::say::tool_main("balbot record", || record(&cli))
}

fn record(cli: &Cli) -> Result<()> {
    balbot_harness::output::refuse_overwrite(&cli.file, cli.force).map_err(anyhow::Error::msg)?;
    let loaded = cli.scenario.as_deref().map(|n| Scenario::load(n)?.with_overrides(cli.rate, None)).transpose()?;
    let stop = balbot_runtime::realtime::termination_flag()?;
    let mut meta = recorder::run_metadata(loaded.as_ref(), cli.scenario.as_deref(), &cli.instance);
    let mut source = balbot_bridge::source::Source::attach("recorder", &cli.instance, &cli.zenoh)?;
    if let Some(endpoint) = &cli.zenoh.zenoh {
        meta.metadata.insert("source".to_string(), format!("zenoh {endpoint} (the bridge's telemetry rate)"));
    }
    let from = cli.zenoh.zenoh.as_ref().map_or("this machine".to_string(), |e| format!("its bridge at {e}"));
    let s = recorder::record(&cli.file, &mut source, meta, &stop, || {
        if cli.ready_line {
            balbot_runtime::say!("ready");
        }
        balbot_runtime::tell!(
            "balbot record: recording robot `{}` from {from} to {} (Ctrl-C ends it)",
            cli.instance,
            cli.file.display()
        )
    })?;
    report(&cli.file, &s);
    Ok(())
}

fn report(file: &Path, s: &RecordStats) {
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
