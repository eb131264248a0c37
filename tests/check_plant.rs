//! `balbot check-plant` against real plant-replacing processes: the
//! simulator plant and the adapter template pass; a plant that never enters
//! safe mode fails, with the point named.

mod common;

use common::{binary, unique_instance};
use std::process::Command;

fn check(tag: &str, plant: &str, extra: &[&str]) -> (Option<i32>, String, String) {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("plant.log");
    let plant_bin = binary(plant);
    let o = Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["check-plant", "--instance", &unique_instance(tag), "--log", log.to_str().unwrap(), "--"])
        .arg(&plant_bin)
        .args(["balance-body", "--duration", "30"])
        .args(extra)
        .output()
        .unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

#[test]
fn the_simulator_plant_conforms() {
    let (code, out, err) = check("sim", "balbot-plant", &[]);
    println!("{out}");
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert!(out.contains("10 passed, 0 failed"), "{out}");
}

#[test]
fn the_adapter_template_conforms() {
    let (code, out, err) = check("template", "balbot-adapter-template", &[]);
    println!("{out}");
    assert_eq!(code, Some(0), "{out}\n{err}");
    assert!(out.contains("PASS refuses a second state publisher"), "{out}");
}

#[test]
fn a_plant_that_never_enters_safe_mode_fails_the_check() {
    let (code, out, err) = check("broken", "balbot-plant", &["--watchdog-periods", "1000000"]);
    println!("{out}");
    assert_ne!(code, Some(0));
    assert!(out.contains("FAIL enters safe mode when the controller goes away"), "{out}");
    assert!(out.contains("no SAFE_MODE within 500 ms"), "{out}");
    assert!(err.contains("does not conform"), "{err}");
}
