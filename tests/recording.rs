//! Recordings: `balbot run --record` read back by the standard `mcap`
//! reader (Python's, no balbot code) against `trajectory.csv`; replay
//! against the controller that ran and against a changed one; a recorder
//! killed with `kill -9`; files that are not recordings refused by name.

mod common;

use balbot_files::files as pout;
use balbot_files::trajectory;
use balbot_observe::record::reader;
use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

fn balbot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_balbot")).args(args).output().expect("balbot runs")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// The standard reader's dump: (topic, seq) → the values it read.
struct Dump {
    values: HashMap<(String, u64), Vec<f64>>,
    counts: HashMap<String, usize>,
    complete: bool,
}

fn python_dump(file: &Path) -> Dump {
    let tool = concat!(env!("CARGO_MANIFEST_DIR"), "/python/tools/mcap_dump.py");
    let o = Command::new("python3").arg(tool).arg(file).output().expect("python3 runs");
    assert!(o.status.success(), "mcap_dump.py: {}", text(&o));
    let mut d = Dump { values: HashMap::new(), counts: HashMap::new(), complete: false };
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        if let Some(rest) = line.strip_prefix("# ") {
            let mut it = rest.split_whitespace();
            match (it.next(), it.next()) {
                (Some("complete"), Some(v)) => d.complete = v == "True",
                (Some(topic), Some(n)) if topic.starts_with('/') => {
                    d.counts.insert(topic.to_string(), n.parse().unwrap());
                }
                _ => {}
            }
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        let values = f[3..].iter().filter(|s| !s.is_empty()).map(|s| s.parse().unwrap()).collect();
        d.values.insert((f[0].to_string(), f[2].parse().unwrap()), values);
    }
    d
}

#[test]
fn a_recorded_run_reads_back_with_the_standard_reader_and_replays_to_the_bit() {
    let dir = tempfile::tempdir().unwrap();
    let (out, file) = (dir.path().join("run"), dir.path().join("run.mcap"));
    let inst = common::unique_instance("rec");
    let o = balbot(&[
        "run",
        "paper-fig3",
        "--duration",
        "5",
        "--instance",
        &inst,
        "--out",
        out.to_str().unwrap(),
        "--record",
        file.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let rows = trajectory::read_csv(&out.join(pout::TRAJECTORY_CSV)).unwrap();
    // The ticks the plant ran (a busy machine may make it skip some: those
    // were never published, so no recorder can see them).
    let plant = pout::PlantStatsFile::read(&out.join(pout::STATS_TOML)).unwrap().stats;
    let ticks = plant.counters.states_published as usize;
    let dump = python_dump(&file);
    assert!(dump.complete);
    let (states, torques) = (dump.counts["/state"], dump.counts["/torque"]);
    println!("recorded {states} states and {torques} torques of {ticks} ticks ({} CSV rows)", rows.len());
    assert!(states * 100 >= ticks * 99 && torques * 100 >= ticks * 99, "{states} / {torques} of {ticks}");
    let stats = dump.counts.get("/stats").copied().unwrap_or(0);
    assert!(stats >= 40, "both roles' stats at 10 Hz over 5 s: {stats}");

    // Row for row: α of every recorded state, and the torque of every
    // answer the plant applied (the next state's applied_seq says which).
    let rec = reader::read(&file, false).unwrap();
    let period = 1e-3;
    let by_tick: HashMap<u64, &balbot_files::TrajectoryRow> =
        rows.iter().map(|r| ((r.t / period).round() as u64, r)).collect();
    let mut compared = (0, 0);
    for s in &rec.states {
        let row = by_tick[&s.seq];
        assert_eq!(dump.values[&("/state".to_string(), s.seq)][0], row.alpha, "α at tick {}", s.seq);
        compared.0 += 1;
        let applied = s.applied_seq;
        if s.seq > 0 && applied == s.seq - 1 {
            if let (Some(tau), Some(prev)) = (dump.values.get(&("/torque".to_string(), applied)), by_tick.get(&applied))
            {
                if !s.has(balbot_wire::state_flags::SATURATED) {
                    assert_eq!((tau[0], tau[1]), (prev.tau1, prev.tau2), "τ at tick {applied}");
                    compared.1 += 1;
                }
            }
        }
    }
    println!("equal to trajectory.csv: α of {} states, τ of {} applied answers", compared.0, compared.1);
    assert!(
        compared.1 * 100 >= plant.counters.answered_in_time as usize * 95,
        "{} of {}",
        compared.1,
        plant.counters.answered_in_time
    );

    let o = balbot(&["replay", file.to_str().unwrap()]);
    println!("{}", text(&o));
    assert!(o.status.success() && text(&o).contains(&format!("torques: {torques} compared, 0 differ")), "{}", text(&o));

    // Another controller: the same binary with a changed gain.
    let changed = dir.path().join("changed.toml");
    let fig3 = balbot_model::builtin::scenario_text("paper-fig3").unwrap();
    std::fs::write(&changed, fig3.replace("k_p = 100.0", "k_p = 101.0")).unwrap();
    assert!(std::fs::read_to_string(&changed).unwrap().contains("k_p = 101.0"));
    let wrapper = dir.path().join("changed-controller.sh");
    let controller = common::binary("balbot-controller");
    std::fs::write(
        &wrapper,
        format!("#!/bin/sh\nshift\nexec '{}' '{}' \"$@\"\n", controller.display(), changed.display()),
    )
    .unwrap();
    Command::new("chmod").arg("+x").arg(&wrapper).status().unwrap();
    let o = balbot(&["replay", file.to_str().unwrap(), "--controller", wrapper.to_str().unwrap()]);
    let t = text(&o);
    println!("{t}");
    assert_eq!(o.status.code(), Some(1), "{t}");
    let differ: usize = t.split(" compared, ").nth(1).and_then(|r| r.split(' ').next()).unwrap().parse().unwrap();
    assert!(differ > 0 && t.contains("first difference: state"), "{t}");

    // The panels, from the recording and from the CSV.
    for (src, sub) in [(file.clone(), "from-mcap"), (out.join(pout::TRAJECTORY_CSV), "from-csv")] {
        let o = balbot(&["plot", src.to_str().unwrap(), "--out", dir.path().join(sub).to_str().unwrap()]);
        assert!(o.status.success(), "{}", text(&o));
        assert!(std::fs::metadata(dir.path().join(sub).join("e_alpha.png")).unwrap().len() > 1000);
    }

    // Played back onto a robot's services, as a robot would publish them.
    let play = common::unique_instance("play");
    let mut probe = common::Tick::attach(&play);
    let player =
        common::spawn("balbot", &["replay", file.to_str().unwrap(), "--publish", "--instance", &play, "--speed", "5"]);
    let mut seen = Vec::new();
    common::wait_until(Duration::from_secs(30), || {
        if let Some(s) = probe.poll().filter(|s| seen.last() != Some(&s.seq)) {
            seen.push(s.seq);
        }
        seen.last().is_some_and(|s| *s + 1 >= 5001)
    });
    let o = common::finish(player, Duration::from_secs(30));
    assert!(o.status.success(), "{}", text(&o));
    println!("replay --publish: a subscriber saw {} states, the last {:?}", seen.len(), seen.last());
    assert!(seen.windows(2).all(|w| w[1] > w[0]) && seen.len() > 10);
}

#[test]
fn a_recorder_killed_mid_run_leaves_a_file_readable_to_its_last_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let (out, file) = (dir.path().join("run"), dir.path().join("cut.mcap"));
    let inst = common::unique_instance("reckill");
    let run = common::spawn(
        "balbot",
        &["run", "paper-fig3", "--duration", "6", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    let mut tick = common::Tick::attach(&inst);
    assert!(common::wait_until(Duration::from_secs(20), || tick.poll().is_some()));
    let mut recorder =
        common::spawn("balbot", &["record", file.to_str().unwrap(), "--instance", &inst, "--scenario", "paper-fig3"]);
    std::thread::sleep(Duration::from_secs(3));
    common::kill9(&mut recorder);
    let o = common::finish(run, Duration::from_secs(60));
    assert!(o.status.success(), "{}", text(&o));
    let dump = python_dump(&file);
    assert!(!dump.complete, "a killed recorder leaves no footer");
    let states = dump.counts.get("/state").copied().unwrap_or(0);
    println!("the standard reader read {states} states from the killed recorder's file");
    assert!(states >= 1000, "{states} states before the kill");
    let lenient = reader::read(&file, true).unwrap();
    assert!(lenient.truncated && lenient.states.len() == states);
    // Refused without --lenient, by name and reason.
    let o = balbot(&["replay", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("cut.mcap") && text(&o).contains("truncated"), "{}", text(&o));
    // The loop saw nothing of it.
    let report = std::fs::read_to_string(out.join("report.txt")).unwrap();
    assert!(report.contains("0 seq gaps (plant), 0 seq gaps (controller), 0 records dropped"), "{report}");
}

#[test]
fn files_that_are_not_balbot_recordings_are_refused_by_name_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let text_file = dir.path().join("notes.mcap");
    std::fs::write(&text_file, "not an mcap file\n").unwrap();
    let o = balbot(&["replay", text_file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("notes.mcap: not an MCAP file"), "{}", text(&o));

    // A recording of another wire version.
    let old = dir.path().join("v2.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&old).unwrap())).unwrap();
    let mut meta = balbot_observe::record::recorder::run_metadata(None, Some("paper-fig3"), "x");
    meta.metadata.insert("wire_version".into(), "2".into());
    w.write_metadata(&meta).unwrap();
    w.finish().unwrap();
    drop(w);
    let o = balbot(&["replay", old.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("v2.mcap: recorded with balbot wire 2"), "{}", text(&o));

    // MCAP, but not balbot's.
    let other = dir.path().join("other.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&other).unwrap())).unwrap();
    w.finish().unwrap();
    drop(w);
    let o = balbot(&["replay", other.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o).contains("other.mcap: no `balbot.run` metadata"), "{}", text(&o));
}

/// Runs whose plant or controller froze for 50 ms (SIGSTOP) — overruns and
/// a controller outage, or misses and safe mode — replay to the bit: what
/// the controller did on its own clock is in the recorded answers. With
/// outer loops (hold-position-real) the outage restarts η_r and keeps the
/// spot the robot holds, and the replay re-creates exactly that.
#[test]
fn recordings_of_runs_with_a_frozen_plant_or_controller_replay_to_the_bit() {
    for (victim, scenario) in [
        ("balbot-plant", "balance-body"),
        ("balbot-controller", "balance-body"),
        ("balbot-plant", "hold-position-real"),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let (out, file) = (dir.path().join("run"), dir.path().join("run.mcap"));
        let inst = common::unique_instance("rec-frozen");
        let run = Command::new(env!("CARGO_BIN_EXE_balbot"))
            .args(["run", scenario, "--duration", "2", "--instance", &inst, "--record"])
            .arg(&file)
            .arg("--out")
            .arg(&out)
            .stdout(std::process::Stdio::null())
            .spawn()
            .unwrap();
        assert!(common::Tick::attach(&inst).wait_for(500, Duration::from_secs(30)), "the run never reached tick 500");
        let pid = common::pid_of(victim, &inst).expect("the victim runs");
        // SAFETY: signalling a process of this test's run, alive (it serves tick 500).
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        // The injected fault: 50 ms frozen (not a wait for anything).
        std::thread::sleep(Duration::from_millis(50));
        // SAFETY: as above.
        unsafe { libc::kill(pid, libc::SIGCONT) };
        let o = run.wait_with_output().unwrap();
        assert!(o.status.success(), "{victim}: {}", text(&o));
        let c = pout::PlantStatsFile::read(&out.join(pout::STATS_TOML)).unwrap().stats.counters;
        match victim {
            "balbot-plant" => assert!(c.overruns >= 1, "the plant's freeze must show: {c:?}"),
            _ => assert!(c.safe_mode_entries >= 1, "the controller's freeze must show: {c:?}"),
        }
        let o = balbot(&["replay", file.to_str().unwrap()]);
        println!("{victim} frozen ({scenario}): {}", text(&o).trim());
        assert!(o.status.success() && text(&o).contains(" 0 differ"), "{victim} ({scenario}): {}", text(&o));
    }
}
