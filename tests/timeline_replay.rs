//! A real-time run, its controller frozen (SIGSTOP) for 50 ms so the plant
//! misses deadlines and goes to safe mode, re-run from its recorded
//! timeline with `balbot sim --timeline`: the trajectory and the counters
//! come out bit for bit. The verdict does not depend on the machine's load:
//! whatever the run's timing was, the timeline holds it.

mod common;

use balbot_files::files::PlantStatsFile;
use common::*;
use std::time::Duration;

fn frozen_run(dir: &std::path::Path, tag: &str, apply: &str) -> PlantStatsFile {
    let inst = unique_instance(tag);
    let out = |n: &str| dir.join(n).to_str().unwrap().to_string();
    let controller = spawn("balbot-controller", &["balance-body", "--instance", &inst, "--out", &out("c")]);
    let plant = spawn(
        "balbot-plant",
        &["balance-body", "--instance", &inst, "--duration", "2", "--apply", apply, "--out", &out("p")],
    );
    assert!(Tick::attach(&inst).wait_for(500, Duration::from_secs(30)), "the run never reached tick 500");
    let pid = controller.id() as i32;
    // SAFETY: signalling our own child, which is alive (it serves the plant).
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    // The injected fault: 50 ms frozen (not a wait for anything).
    std::thread::sleep(Duration::from_millis(50));
    // SAFETY: as above.
    unsafe { libc::kill(pid, libc::SIGCONT) };
    assert_success("plant", &finish(plant, Duration::from_secs(30)));
    assert_success("controller", &finish(controller, Duration::from_secs(10)));
    PlantStatsFile::read(&dir.join("p/plant-stats.toml")).unwrap()
}

fn replay(dir: &std::path::Path, scenario: &str) -> std::process::Output {
    let timeline = dir.join("p/plant-timeline.csv");
    let out = dir.join("replayed");
    run("balbot", &["sim", scenario, "--timeline", timeline.to_str().unwrap(), "--out", out.to_str().unwrap()])
}

#[test]
fn a_real_time_run_with_misses_and_safe_mode_replays_bit_for_bit_from_its_timeline() {
    for apply in ["same-tick", "next-tick"] {
        let dir = tempfile::tempdir().unwrap();
        let stats = frozen_run(dir.path(), &format!("retime-{apply}"), apply);
        let c = &stats.stats.counters;
        println!(
            "{apply}: {} states, {} misses, {} safe-mode entries, {} skipped",
            c.states_published, c.deadline_misses, c.safe_mode_entries, c.skipped_ticks
        );
        assert!(c.deadline_misses >= 3 && c.safe_mode_entries >= 1, "the freeze must show: {c:?}");
        let o = replay(dir.path(), "balance-body");
        let said = String::from_utf8_lossy(&o.stdout).to_string();
        println!("{said}{}", stderr(&o));
        assert!(o.status.success(), "{apply}: the replay differs");
        assert!(said.contains(" 0 differ; counters: all equal"), "{said}");
    }
}

#[test]
fn a_timeline_of_another_scenario_or_a_truncated_one_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    frozen_run(dir.path(), "retime-bad", "same-tick");
    let o = replay(dir.path(), "paper-fig3");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("a timeline of scenario `balance-body`, not of `paper-fig3`"), "{}", stderr(&o));
    let path = dir.path().join("p/plant-timeline.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, &text[..text.len() / 2]).unwrap();
    let o = replay(dir.path(), "balance-body");
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("plant-timeline.csv: truncated"), "{}", stderr(&o));
}

/// A run driven live (`balbot drive --live`) and stopped by its operator
/// (`balbot stop`) re-runs from its two timelines — the plant's, and the
/// controller's with the commands and the stop only the controller saw —
/// bit for bit. Without the controller's, the same replay differs.
#[test]
fn a_run_driven_live_and_stopped_by_its_operator_replays_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    let inst = unique_instance("retime-live");
    let out = dir.path().join("run");
    let script = dir.path().join("live.toml");
    std::fs::write(&script, "commands = [ { at_s = 0.5, v_m_s = 0.2 } ]\n").unwrap();
    // --rt: so that a busy machine does not drop the robot (a fall would
    // fail the run; the replay's verdict holds whatever the timing was).
    let robot = spawn(
        "balbot",
        &["run", "hold-position-real", "--duration", "6", "--rt", "--instance", &inst, "--out", out.to_str().unwrap()],
    );
    let mut tick = Tick::attach(&inst);
    assert!(wait_until(Duration::from_secs(30), || tick.poll().is_some()), "the robot runs");
    let mut drive = spawn("balbot", &["drive", "--script", script.to_str().unwrap(), "--live", "--instance", &inst]);
    assert!(
        wait_until(Duration::from_secs(30), || tick.poll().is_some_and(|s| s.plant_time_s() > 2.5)),
        "the run reached 2.5 s"
    );
    assert_success("balbot stop", &run("balbot", &["stop", "--instance", &inst]));
    assert_success("balbot run", &finish(robot, Duration::from_secs(60)));
    kill9(&mut drive);
    let given = balbot_controller::timeline::read(&out.join("sessions/controller-0/controller-timeline.csv")).unwrap();
    use balbot_controller::timeline::ControllerCue;
    let commands = given.iter().filter(|c| matches!(c, ControllerCue::Command { .. })).count();
    let stops = given.iter().filter(|c| matches!(c, ControllerCue::Stop { .. })).count();
    println!("the controller was given {commands} commands and {stops} stop(s)");
    assert!(commands > 0 && stops == 1, "the live drive and the stop are in the controller's timeline: {given:?}");
    let timeline = out.join("sessions/plant-0/plant-timeline.csv");
    let replay = |extra: &[&str]| {
        let replayed = dir.path().join(format!("replayed{}", extra.len()));
        let mut args = vec!["sim", "hold-position-real", "--timeline", timeline.to_str().unwrap()];
        args.extend(extra);
        args.extend(["--out", replayed.to_str().unwrap()]);
        let o = run("balbot", &args);
        (o.status.code(), format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o)))
    };
    let (code, said) = replay(&[]);
    println!("{said}");
    assert_eq!(code, Some(0), "the replay differs: {said}");
    assert!(said.contains(" 0 differ; counters: all equal"), "{said}");
    // Given nothing (a controller timeline with no cues), it differs: the commands moved the robot.
    let empty = dir.path().join("empty.csv");
    let text = std::fs::read_to_string(out.join("sessions/controller-0/controller-timeline.csv")).unwrap();
    let mut lines = text.lines();
    std::fs::write(&empty, format!("{}\n{}\nend,,,,,,,,,,,,,,\n", lines.next().unwrap(), lines.next().unwrap()))
        .unwrap();
    let (code, said) = replay(&["--controller-timeline", empty.to_str().unwrap()]);
    assert_eq!(code, Some(1), "without the commands the replay must differ: {said}");
}
