//! The plant's clock never waits on its peer, and never bursts: checked on
//! the real processes with criteria a busy machine does not change (how far
//! the tick count advances, what the samples say), while the timing figures
//! themselves go to `balbot bench`.

mod common;

use balbot_plant::timeline::Cue;
use balbot_wire::{state_flags, StateSample};
use common::*;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const PERIOD_NS: u64 = 1_000_000;

fn start_run(inst: &str, out: &std::path::Path, duration_s: &str) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["run", "paper-fig3", "--duration", duration_s, "--instance", inst, "--respawn", "0"])
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The controller frozen (SIGSTOP) for 3 s of an 8 s run at 1 kHz, event
/// mode: every unanswered wait ends at its deadline, so the plant's tick
/// count keeps pace with the wall clock (with iceoryx2's own timed wait it
/// advanced once per ~8 ms jiffy-rounded timeout, an eighth of the rate);
/// the drives go safe and come back once the controller runs again.
#[test]
fn a_frozen_controller_does_not_slow_the_plants_clock() {
    let inst = unique_instance("clock-ctl");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let run = start_run(&inst, &out, "8");
    let mut tick = Tick::attach(&inst);
    assert!(tick.wait_for(2500, Duration::from_secs(60)));
    let pid = pid_of("balbot-controller", &inst).expect("the controller runs");
    signal_pid(pid, libc::SIGSTOP);
    let stopped = Instant::now();
    let seq_at_stop = tick.poll().unwrap().seq;
    std::thread::sleep(Duration::from_secs(3));
    let seq_at_cont = tick.poll().unwrap().seq;
    let frozen_for = stopped.elapsed();
    signal_pid(pid, libc::SIGCONT);
    let o = finish(run, Duration::from_secs(60));
    assert_completed("balbot run", &o);

    let advanced = seq_at_cont - seq_at_stop;
    let expected = frozen_for.as_nanos() as u64 / PERIOD_NS;
    println!("controller frozen {:.3} s: the plant advanced {advanced} ticks of {expected}", frozen_for.as_secs_f64());
    assert!(advanced * 10 >= expected * 9, "the plant's clock slowed: {advanced} ticks in {expected} periods");
    let stats = balbot_files::files::PlantStatsFile::read(&out.join("plant-stats.toml")).unwrap();
    let s = &stats.stats;
    println!(
        "safe mode {} / {} ticks; overshoot {:?}; jitter p99 {:.1} us",
        s.counters.safe_mode_entries,
        s.counters.safe_mode_ticks,
        stats.latency.get("deadline_overshoot").map(|p| (p.count, p.p99_ns)),
        stats.latency["jitter"].p99_ns as f64 / 1e3
    );
    assert!(s.counters.safe_mode_entries >= 1 && s.counters.safe_mode_exits >= 1, "{s:?}");
    assert!(s.counters.safe_mode_ticks as f64 >= 0.9 * expected as f64, "safe through the freeze: {s:?}");
    assert!(stats.latency["deadline_overshoot"].count >= expected * 9 / 10, "every unanswered deadline measured");
}

/// The plant frozen for 50 ms: afterwards it does not fire the missed ticks
/// back to back; it skips them (flagged and counted), and its simulated time
/// moved on by the time that really passed.
#[test]
fn a_frozen_plant_skips_the_missed_ticks_instead_of_bursting() {
    let inst = unique_instance("clock-plant");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let monitor = Monitor::start(&inst);
    let run = start_run(&inst, &out, "4");
    let mut tick = Tick::attach(&inst);
    assert!(tick.wait_for(1500, Duration::from_secs(60)));
    let pid = pid_of("balbot-plant", &inst).expect("the plant runs");
    signal_pid(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(50));
    signal_pid(pid, libc::SIGCONT);
    let o = finish(run, Duration::from_secs(60));
    assert_completed("balbot run", &o);
    let rec = monitor.stop();

    // The freeze on the plant's own clock: the longest gap between its
    // wake-ups (its timeline). It is the wake-up that judges lateness; a
    // freeze that lands between a wake-up and its publish delays that
    // tick's state, which was on time, and the tick after it is the late one.
    let timeline = balbot_files::timeline::read(&out.join("sessions/plant-0/plant-timeline.csv")).unwrap();
    let start_ns = timeline.cues.iter().find_map(|c| match c {
        Cue::Start { now_ns } => Some(now_ns + PERIOD_NS),
        _ => None,
    });
    let wakes: Vec<u64> = timeline
        .cues
        .iter()
        .filter_map(|c| if let Cue::TickDue { now_ns, .. } = c { Some(*now_ns) } else { None })
        .collect();
    let w = wakes.windows(2).max_by_key(|w| w[1] - w[0]).unwrap();
    assert!(w[1] - w[0] >= 45_000_000, "the freeze shows as a pause of {} ns between wake-ups", w[1] - w[0]);
    // The first state published after that wake-up is its tick's.
    let states: &[StateSample] = &rec.states;
    let i = states.iter().position(|s| s.publish_time_ns >= w[1]).expect("a state after the freeze") - 1;
    let (before, after) = (&states[i], &states[i + 1]);
    let skipped = after.seq - before.seq - 1;
    let sim_advance_ns = after.plant_time_ns - before.plant_time_ns;
    println!(
        "longest pause {:.1} ms between wake-ups; ticks {} and {}: {skipped} ticks skipped, simulated time advanced {:.1} ms",
        (w[1] - w[0]) as f64 / 1e6,
        before.seq,
        after.seq,
        sim_advance_ns as f64 / 1e6
    );
    assert!(after.has(state_flags::SKIPPED), "the first state after the freeze says ticks were skipped");
    // It skipped exactly the whole periods it woke late, and its robot
    // moved on by the time that passed, within the period of lateness each
    // wake-up may have — whatever the machine's load.
    let due_ns = start_ns.unwrap() + (before.seq + 1) * PERIOD_NS;
    let late_periods = (w[1] - due_ns) / PERIOD_NS;
    println!(
        "woke {:.3} ms after tick {} was due: {late_periods} whole periods late",
        (w[1] - due_ns) as f64 / 1e6,
        before.seq + 1
    );
    assert_eq!(skipped, late_periods, "skipped {skipped} ticks for {late_periods} whole periods late");
    let drift = sim_advance_ns as i64 - (w[1] - w[0]) as i64;
    assert!(drift.unsigned_abs() < 2 * PERIOD_NS, "simulated time {sim_advance_ns} ns vs woken {} ns", w[1] - w[0]);
    // No burst: the ticks after the freeze keep (at least) their period.
    let intervals: Vec<u64> =
        states[i + 1..].windows(2).take(50).map(|w| w[1].publish_time_ns - w[0].publish_time_ns).collect();
    let short = intervals.windows(3).any(|w| w.iter().all(|d| *d < PERIOD_NS / 4));
    assert!(!short, "three consecutive ticks less than a quarter period apart after the freeze: {intervals:?}");
    let stats = balbot_files::files::PlantStatsFile::read(&out.join("plant-stats.toml")).unwrap().stats;
    assert!(stats.counters.skipped_ticks >= skipped && stats.counters.overruns >= 1, "{stats:?}");
}
