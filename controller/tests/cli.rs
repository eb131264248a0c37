//! The controller binary refuses bad input before touching shared memory.

use std::process::Command;

fn controller(args: &[&str]) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_balbot-controller")).args(args).output().expect("runs");
    (o.status.code(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn open_loop_scenario_is_refused() {
    let (code, err) = controller(&["open-loop-yaw", "--instance", "cli-test"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("open-loop scenario"), "{err}");
}

#[test]
fn bad_options_are_named() {
    let (code, err) = controller(&["balance-body", "--wait", "sometimes"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("sometimes"), "{err}");
    let (code, err) = controller(&["balance-body", "--instance", "bad/name"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("bad/name"), "{err}");
    let (code, err) = controller(&["no-such-scenario"]);
    assert_eq!(code, Some(2));
    assert!(err.contains("no-such-scenario") && err.contains("not a built-in"), "{err}");
}
