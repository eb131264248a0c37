//! `balbot sim SCENARIO --timeline FILE`: a recorded run's timeline
//! (`plant-timeline.csv`) re-run through the tick cores over the simulator
//! backend. Each cue reaches the plant's core at its recorded time, each
//! torque sample as the replayed controller answers the replayed state —
//! stamped as the recorded one was — so a real-time run's misses, skips
//! and safe mode come out again, and its trajectory and counters with them:
//! the proof that the processes are the cores plus IO, and a deterministic
//! test case of any odd run.
//!
//! What the plant's timeline cannot see is the controller's own clock: an
//! outage it noticed, or a restart. Both re-initialise η_r and say so with
//! REINITIALISED on the answer, which the timeline keeps; where the
//! replayed controller would not have re-initialised, it is given the
//! outage the flag reports.

use crate::offline::SimRun;
use balbot_controller::timeline::ControllerCue;
use balbot_core::control::tick::{ControllerRules, ControllerTick};
use balbot_core::control::Controller;
use balbot_core::plant::tick::{Output, PlantTick};
use balbot_files::timeline::Timeline;
use balbot_hardware::Backend;
use balbot_model::{Model, Scenario};
use balbot_plant::timeline::Cue;
use balbot_simulator::{SimBackend, Simulator};
use balbot_wire::{torque_flags, StateSample, TorqueCommand};
use std::collections::HashMap;

#[derive(Debug, thiserror::Error)]
pub enum TimelineReplayError {
    #[error("{file}: a timeline of scenario `{recorded}`, not of `{given}`")]
    OtherScenario { file: String, recorded: String, given: String },
    #[error("{file}: {0}", file = .1)]
    Scenario(balbot_model::ConfigError, String),
    #[error("{file}: an open-loop scenario has no controller to replay", file = .0)]
    OpenLoop(String),
    #[error("{file}: {0}", file = .1)]
    Design(balbot_core::control::lqr::LqrError, String),
    #[error("{file}: cue {index} ({cue:?}) out of order: {why}")]
    Order { file: String, index: usize, cue: Cue, why: &'static str },
}

/// The scenario as the run had it: the timeline's period and length.
pub fn scenario_of(given: Scenario, timeline: &Timeline, file: &str) -> Result<Scenario, TimelineReplayError> {
    let h = &timeline.header;
    if h.scenario != given.spec.name {
        return Err(TimelineReplayError::OtherScenario {
            file: file.into(),
            recorded: h.scenario.clone(),
            given: given.spec.name.clone(),
        });
    }
    let rate_hz = 1e9 / h.period_ns as f64;
    let duration_s = h.tick.ticks.map_or(0.0, |t| t as f64 * h.period_ns as f64 * 1e-9);
    let mut s = given
        .with_overrides(Some(rate_hz), Some(duration_s))
        .map_err(|e| TimelineReplayError::Scenario(e, file.into()))?;
    // The recorded run was two processes, sampled whatever the scenario's
    // mode: its apply mode holds as recorded.
    s.spec.plant.apply = h.tick.apply;
    Ok(s)
}

/// Re-run `timeline` on `scenario` (see [`scenario_of`]); `given`, the
/// controller's own timeline, holds the commands, stops and intruders'
/// states its driver gave it (empty: none were), each before the state it names.
pub fn replay(
    scenario: &Scenario,
    timeline: &Timeline,
    given: &[ControllerCue],
    file: &str,
) -> Result<SimRun, TimelineReplayError> {
    let controller = Controller::for_scenario(scenario)
        .map_err(|e| TimelineReplayError::Design(e, file.into()))?
        .ok_or_else(|| TimelineReplayError::OpenLoop(file.into()))?;
    let mut ctl = ControllerTick::new(ControllerRules::DEFAULT, controller);
    let mut backend = SimBackend::new(Simulator::for_scenario(scenario));
    let _ = backend.activate();
    let model = Model::new(scenario.robot);
    let (form, push) = (scenario.actuation(), scenario.spec.push);
    let mut plant = PlantTick::new(timeline.header.tick);
    let mut published: HashMap<u64, StateSample> = HashMap::new();
    let mut answers: HashMap<u64, TorqueCommand> = HashMap::new();
    let mut rows = Vec::new();
    let mut seq = None;
    let mut given = given.iter().peekable();
    for (index, cue) in timeline.cues.iter().enumerate() {
        let order = |why| TimelineReplayError::Order { file: file.into(), index, cue: *cue, why };
        match *cue {
            Cue::Nothing | Cue::End => {}
            Cue::Start { now_ns } => {
                plant.start(now_ns);
            }
            Cue::TickDue { now_ns, stop } => seq = Some(plant.tick_due(now_ns, stop).seq),
            Cue::Published { now_ns } => {
                let seq = seq.ok_or_else(|| order("a publish before any tick"))?;
                let measured = backend.read(seq).unwrap_or_default();
                let truth = backend.ground_truth().unwrap_or(measured);
                let header = plant.state_read(&measured, &truth);
                published.insert(seq, header.sample(&measured, now_ns, backend.drive_status()));
                plant.published(now_ns);
            }
            Cue::Torque { now_ns, seq: answered, publish_time_ns, receive_time_ns, flags } => {
                let command = match (answers.get(&answered), published.get(&answered)) {
                    (Some(again), _) => *again,
                    (None, Some(state)) => {
                        while let Some(g) = given.next_if(|g| g.before_seq().is_none_or(|s| s <= state.seq)) {
                            give(&mut ctl, g);
                        }
                        let c = answer(&mut ctl, state, receive_time_ns, flags);
                        answers.insert(answered, c);
                        c
                    }
                    // Never published here: foreign, its content irrelevant.
                    (None, None) => TorqueCommand { seq: answered, receive_time_ns, ..TorqueCommand::default() },
                };
                plant.on_torque(now_ns, &TorqueCommand { publish_time_ns, ..command });
            }
            Cue::Decide { now_ns } => {
                let decision = plant.decide(now_ns);
                let applied = backend.write(&decision.command_nm).unwrap_or_default();
                plant.applied(&applied);
            }
            Cue::Rearm => plant.request_rearm(),
            Cue::Intruder { pid } => plant.on_intruder(pid),
            Cue::Finish { now_ns } => plant.finish(now_ns),
        }
        plant.drain(|o| {
            if let Output::Row(r) = o {
                rows.push(balbot_files::trajectory::row(&r, &model, form, push));
            }
        });
    }
    plant.close();
    Ok(SimRun { rows, plant: plant.counters().clone(), controller: Some(ctl.counters().clone()) })
}

/// What the controller's driver gave its core before a state.
fn give(ctl: &mut ControllerTick, cue: &ControllerCue) {
    match *cue {
        ControllerCue::Command { origin, command, .. } => ctl.on_command(origin, &command),
        ControllerCue::Stop { commander, .. } => ctl.request_stop(commander),
        ControllerCue::Intruders { pid, count, .. } => (0..count).for_each(|_| ctl.on_intruder(pid)),
        ControllerCue::Nothing | ControllerCue::End => {}
    }
}

/// The replayed controller's answer to `state`, taken at `receive_ns`; an
/// outage the recorded answer's REINITIALISED reports, and the replay
/// would not have had, is given to it first.
fn answer(ctl: &mut ControllerTick, state: &StateSample, receive_ns: u64, recorded_flags: u32) -> TorqueCommand {
    let reinitialised = |flags: u32| flags & torque_flags::REINITIALISED != 0;
    // Only an answer the record says restarted may need the outage: keep
    // the controller as it was for those alone.
    let before = reinitialised(recorded_flags).then(|| ctl.clone());
    let Some(a) = ctl.on_state(receive_ns, 0, state) else { return TorqueCommand::default() };
    let command = match before {
        Some(before) if !reinitialised(a.command.flags) => {
            *ctl = before;
            ctl.on_silence(u64::MAX);
            ctl.on_state(receive_ns, 0, state).map_or(a.command, |again| again.command)
        }
        _ => a.command,
    };
    ctl.drain(|_| {});
    command
}

/// How a replay compares with the run it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub rows: usize,
    pub rows_differ: usize,
    pub first_row: Option<String>,
    /// Counters whose values differ: (name, recorded, replayed).
    pub counters_differ: Vec<(&'static str, String, String)>,
    /// Neither file was beside the timeline: nothing to compare.
    pub nothing: bool,
}

/// A replay that differs from its run (exit 1).
#[derive(Debug, thiserror::Error)]
#[error("the replay differs from the run: {0}")]
pub struct Differs(pub String);

impl std::fmt::Display for Comparison {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.nothing {
            return write!(f, "no trajectory.csv and plant-stats.toml beside the timeline: nothing compared");
        }
        write!(f, "trajectory: {} rows compared, {} differ", self.rows, self.rows_differ)?;
        if let Some(first) = &self.first_row {
            write!(f, " (first: {first})")?;
        }
        if self.counters_differ.is_empty() {
            write!(f, "; counters: all equal")
        } else {
            let list: Vec<String> =
                self.counters_differ.iter().map(|(n, a, b)| format!("{n} {a} recorded, {b} replayed")).collect();
            write!(f, "; counters differ: {}", list.join(", "))
        }
    }
}

impl Comparison {
    pub fn into_result(self) -> anyhow::Result<()> {
        if self.rows_differ == 0 && self.counters_differ.is_empty() {
            Ok(())
        } else {
            Err(Differs(self.to_string()).into())
        }
    }
}

/// Compare the replayed trajectory (a file, written like the run's) and
/// counters with the run's in `dir`, line for line and counter for counter.
/// The record rings' drops are the run's own, not the rules': not compared.
pub fn compare(
    dir: &std::path::Path,
    replayed: &std::path::Path,
    counters: &balbot_core::plant::counters::PlantCounters,
) -> anyhow::Result<Comparison> {
    use anyhow::Context as _;
    let recorded_csv = dir.join(balbot_files::files::TRAJECTORY_CSV);
    let stats = dir.join(balbot_files::files::STATS_TOML);
    if !recorded_csv.exists() && !stats.exists() {
        return Ok(Comparison { rows: 0, rows_differ: 0, first_row: None, counters_differ: vec![], nothing: true });
    }
    let read = |p: &std::path::Path| std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()));
    let (a, b) = (read(&recorded_csv)?, read(replayed)?);
    let (a, b): (Vec<&str>, Vec<&str>) = (a.lines().collect(), b.lines().collect());
    let mut cmp = Comparison {
        rows: a.len().max(b.len()).saturating_sub(1),
        rows_differ: 0,
        first_row: None,
        counters_differ: vec![],
        nothing: false,
    };
    for i in 1..a.len().max(b.len()) {
        let (x, y) = (a.get(i).copied().unwrap_or("(none)"), b.get(i).copied().unwrap_or("(none)"));
        if x != y {
            cmp.rows_differ += 1;
            cmp.first_row.get_or_insert_with(|| format!("row {i}: recorded `{x}`, replayed `{y}`"));
        }
    }
    let recorded = balbot_files::files::PlantStatsFile::read(&stats)
        .with_context(|| format!("reading {}", stats.display()))?
        .stats
        .counters;
    let own = balbot_core::plant::counters::PlantCounters {
        dropped_records: recorded.dropped_records,
        dropped_events: recorded.dropped_events,
        ..counters.clone()
    };
    for ((name, x), (_, y)) in recorded.entries().into_iter().zip(own.entries()) {
        if x != y {
            cmp.counters_differ.push((name, x, y));
        }
    }
    Ok(cmp)
}
