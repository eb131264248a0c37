//! `balbot drive --script FILE`: a timed list of goals, planned (all sent
//! at once, each starting on the tick of its plant time) or live.

use super::link::Link;
use super::DriveArgs;
use anyhow::{bail, Result};
use balbot_model::config::{parse_toml, read_config_text, ConfigError};
use balbot_model::motion::{validate_commands, DriveScript, MotionLimits};
use balbot_model::{Goal, Scenario};
use std::path::Path;
use std::time::{Duration, Instant};

/// A live goal is repeated this often while it holds (well inside the
/// controller's default 0.5 s command timeout).
pub const KEEPALIVE: Duration = Duration::from_millis(100);
/// The controller queues at most this many goals.
pub const MAX_ENTRIES: usize = balbot_wire::services::COMMAND_BUFFER;
pub use balbot_model::motion::SANITY_LIMITS;

/// Read and check a script: keys, numbers, time order, one kind per entry,
/// modes the wire has, speeds within `limits`.
pub fn load(path: &Path, limits: &MotionLimits) -> Result<DriveScript, ConfigError> {
    parse(&read_config_text(path)?, &path.display().to_string(), limits)
}

/// [`load`] of a script's text; `origin` names it in errors.
pub fn parse(text: &str, origin: &str, limits: &MotionLimits) -> Result<DriveScript, ConfigError> {
    let script: DriveScript = parse_toml(text, origin)?;
    validate_commands(origin, "commands", &script.commands, limits)?;
    if script.commands.is_empty() {
        return Err(ConfigError::new(origin, "commands", "the script has no entries"));
    }
    if script.commands.len() > MAX_ENTRIES {
        return Err(ConfigError::new(
            origin,
            "commands",
            format!("at most {MAX_ENTRIES} entries (the controller's queue), got {}", script.commands.len()),
        ));
    }
    Ok(script)
}

fn limits(args: &DriveArgs) -> Result<MotionLimits> {
    let Some(name) = &args.scenario else { return Ok(SANITY_LIMITS) };
    let scenario = Scenario::load(name)?;
    match &scenario.spec.motion {
        Some(m) => Ok(m.limits),
        None => bail!("{}: the scenario has no [motion] table, so no limits to check against", scenario.origin),
    }
}

fn ns(s: f64) -> u64 {
    (s * 1e9).round() as u64
}

pub fn run(args: &DriveArgs, path: &Path) -> Result<()> {
    let script = load(path, &limits(args)?)?;
    let entries = script
        .commands
        .iter()
        .map(|c| c.goal().map(|g| (c.at_s, g)))
        .collect::<Result<Vec<(f64, Goal)>, String>>()
        .map_err(anyhow::Error::msg)?;
    let mut link = Link::open(&args.instance, &args.zenoh)?;
    let base_s = if args.plant_time { 0.0 } else { link.wait_for_state(args.connect_timeout)?.plant_time_s() };
    let last_s = base_s + entries.last().map_or(0.0, |e| e.0);
    if args.live || link.is_remote() {
        if !args.live {
            balbot_runtime::tell!(
                "balbot drive: through a bridge the script is sent live (each goal when due, kept alive): \
                 a planned goal would outlive the link"
            );
        }
        link.wait_for_controller(args.connect_timeout)?;
        live(&mut link, base_s, &entries)?;
    } else {
        // Planned: into the service's history at once (a controller that
        // comes later still gets them), each stamped with its start; a
        // start of 0 would mean "on receipt", so plant time 0 is 1 ns.
        for (at_s, goal) in &entries {
            link.send(goal, ns(base_s + at_s).max(1))?;
        }
        link.wait_for_controller(args.connect_timeout)?;
    }
    // Done when the plant's clock has passed the last entry's start.
    while !link.plant_finished() && link.state.is_none_or(|s| s.plant_time_s() < last_s) {
        link.sleep_poll(Duration::from_millis(1))?;
    }
    // The last answers carry the verdict on the last entries.
    link.sleep_poll(Duration::from_millis(20))?;
    link.confirm()?;
    balbot_runtime::tell!("{}", link.summary(entries.len()));
    Ok(())
}

/// Each goal when its plant time comes, repeated every KEEPALIVE.
fn live(link: &mut Link, base_s: f64, entries: &[(f64, Goal)]) -> Result<()> {
    let mut next = 0;
    let mut current: Option<Goal> = None;
    let mut last_sent = Instant::now();
    loop {
        link.poll()?;
        let now_s = link.state.map_or(0.0, |s| s.plant_time_s());
        if link.plant_finished() {
            return Ok(());
        }
        while next < entries.len() && base_s + entries[next].0 <= now_s {
            current = Some(entries[next].1);
            next += 1;
            last_sent = Instant::now() - KEEPALIVE;
        }
        if let Some(goal) = current.filter(|_| last_sent.elapsed() >= KEEPALIVE) {
            link.send(&goal, 0)?;
            last_sent = Instant::now();
        }
        if next == entries.len() && matches!(current, Some(Goal::Hold) | None) {
            return Ok(());
        }
        // A last goal that moves is kept alive until the plant's run ends
        // or the commander is stopped (then the deadman stops the robot).
        std::thread::sleep(Duration::from_millis(1));
    }
}
