//! One run's files from its sessions: the launcher gives every plant and
//! controller process a folder of its own (`DIR/sessions/plant-N`, ...), and
//! after the run merges them into `DIR` — `trajectory.csv` with a `session`
//! column and `t` on the run's clock, counters summed, histograms added
//! exactly (from their `.hdr` files), events in order. With one session of
//! each, the merged files equal that session's.
//!
//! A session killed with SIGKILL leaves what it streamed (its trajectory and
//! events, up to the record writer's last drain) but no counters or
//! histograms; the merge says so instead of guessing them.

use crate::launch::{session_dir, Role};
use anyhow::{Context, Result};
use balbot_controller::output::{self as cout, ControllerStatsFile};
use balbot_core::plant::log::EventRow;
use balbot_files::files::{self as pout, PlantStatsFile};
use balbot_files::TrajectoryRow;
use balbot_runtime::latency::{Latency, StatsFile};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// What the merge found.
#[derive(Debug, Clone, Default)]
pub struct Merged {
    /// Plant events of every session, `t_s` on the run's clock.
    pub events: Vec<EventRow>,
    /// CLOCK_MONOTONIC of the first session's tick 0 [ns].
    pub run_start_ns: Option<u64>,
    /// Sessions that left no counters (killed), said as a sentence.
    pub without_stats: Vec<String>,
}

/// Merge `plant_sessions` and `controller_sessions` sessions into `out`.
pub fn merge(out: &Path, plant_sessions: u32, controller_sessions: u32) -> Result<Merged> {
    let mut merged = Merged::default();
    let mut starts = Vec::new();
    for n in 0..plant_sessions {
        let path = session_dir(out, Role::Plant, n).join(pout::EVENTS_CSV);
        let rows = if path.exists() {
            pout::read_events(&path).with_context(|| format!("reading {}", path.display()))?
        } else {
            Vec::new()
        };
        let start = rows.iter().find(|r| r.event == "clock-started").and_then(|r| r.count);
        starts.push(start);
        merged.run_start_ns = merged.run_start_ns.or(start);
        let offset = offset_s(merged.run_start_ns, start);
        merged.events.extend(rows.into_iter().filter(|r| r.event != "clock-started").map(|mut r| {
            r.session = n;
            r.t_s += offset;
            r
        }));
    }
    merge_trajectories(out, &starts, merged.run_start_ns)?;
    let events = out.join(pout::EVENTS_CSV);
    let mut w = csv::Writer::from_path(&events).with_context(|| format!("creating {}", events.display()))?;
    for e in &merged.events {
        w.serialize(e)?;
    }
    w.flush()?;
    merge_stats::<balbot_plant::process::PlantStats>(
        out,
        Role::Plant,
        plant_sessions,
        pout::STATS_TOML,
        &pout::HISTOGRAM_FILES,
        |a, b| a.absorb(b),
        &mut merged.without_stats,
    )?;
    merge_stats::<balbot_controller::process::ControllerStats>(
        out,
        Role::Controller,
        controller_sessions,
        cout::STATS_TOML,
        &cout::HISTOGRAM_FILES,
        |a, b| a.absorb(b),
        &mut merged.without_stats,
    )?;
    Ok(merged)
}

/// Seconds from the run's start to a session's [s] (0 when either is unknown).
fn offset_s(run_start_ns: Option<u64>, session_start_ns: Option<u64>) -> f64 {
    match (run_start_ns, session_start_ns) {
        (Some(run), Some(s)) => s.saturating_sub(run) as f64 * 1e-9,
        _ => 0.0,
    }
}

/// Stream every plant session's rows into `out/trajectory.csv` (one session:
/// the file itself, linked, not copied — it may hold days of ticks).
fn merge_trajectories(out: &Path, starts: &[Option<u64>], run_start_ns: Option<u64>) -> Result<()> {
    let target = out.join(pout::TRAJECTORY_CSV);
    let _ = std::fs::remove_file(&target);
    if let [_] = starts {
        let only = session_dir(out, Role::Plant, 0).join(pout::TRAJECTORY_CSV);
        if !only.exists() {
            std::fs::write(&target, "")?;
        } else if std::fs::hard_link(&only, &target).is_err() {
            std::fs::copy(&only, &target).with_context(|| format!("copying {}", only.display()))?;
        }
        return Ok(());
    }
    let mut writer = csv::Writer::from_path(&target).with_context(|| format!("creating {}", target.display()))?;
    for (n, start) in starts.iter().enumerate() {
        let path = session_dir(out, Role::Plant, n as u32).join(pout::TRAJECTORY_CSV);
        if !path.exists() {
            continue;
        }
        let offset = offset_s(run_start_ns, *start);
        let mut reader = csv::Reader::from_path(&path).with_context(|| format!("reading {}", path.display()))?;
        for row in reader.deserialize::<TrajectoryRow>() {
            // A killed writer may leave a torn last line: the rows before it stand.
            let Ok(mut row) = row else { break };
            row.session = n as u32;
            row.t += offset;
            writer.serialize(row)?;
        }
    }
    writer.flush()?;
    Ok(())
}

/// Sum the counters and add the histograms of every session of `role` that
/// wrote them, into `out/<stats_name>` and `out/<hgrm>` (+ `.hdr`).
fn merge_stats<S: Serialize + DeserializeOwned + Clone>(
    out: &Path,
    role: Role,
    sessions: u32,
    stats_name: &str,
    hists: &[(&str, &str)],
    absorb: impl Fn(&mut S, &S),
    without: &mut Vec<String>,
) -> Result<()> {
    let mut total: Option<StatsFile<S>> = None;
    let mut merged: BTreeMap<&str, Latency> = hists.iter().map(|(name, _)| (*name, Latency::new())).collect();
    for n in 0..sessions {
        let dir = session_dir(out, role, n);
        let Ok(file) = StatsFile::<S>::read(&dir.join(stats_name)) else {
            without.push(match role {
                Role::Plant => format!(
                    "balbot-plant session {n} left no counters or histograms (killed?); its trajectory and \
                     events are merged up to its end"
                ),
                Role::Controller => format!("balbot-controller session {n} left no counters or histograms (killed?)"),
            });
            continue;
        };
        for (name, hgrm) in hists {
            let hdr = dir.join(hgrm).with_extension("hdr");
            let hist = Latency::read_hdr(&hdr).with_context(|| format!("reading {}", hdr.display()))?;
            if let Some(m) = merged.get_mut(name) {
                m.add(&hist);
            }
        }
        match total.as_mut() {
            Some(t) => absorb(&mut t.stats, &file.stats),
            None => total = Some(file),
        }
    }
    let Some(mut total) = total else { return Ok(()) };
    for (name, hgrm) in hists {
        let hist = &merged[name];
        hist.write_hgrm(&out.join(hgrm))?;
        hist.write_hdr(&out.join(hgrm).with_extension("hdr"))?;
        total.latency.insert(name.to_string(), hist.percentiles());
    }
    total.write(&out.join(stats_name)).with_context(|| format!("writing {}", out.join(stats_name).display()))?;
    Ok(())
}

/// The merged plant and controller stats, if any session wrote them.
pub fn read_stats(out: &Path) -> (Option<PlantStatsFile>, Option<ControllerStatsFile>) {
    (
        PlantStatsFile::read(&out.join(pout::STATS_TOML)).ok(),
        ControllerStatsFile::read(&out.join(cout::STATS_TOML)).ok(),
    )
}
