//! docs/balbot_wire.h describes the same bytes as interfaces/src/wire.rs:
//! a C program compiled against the header prints every size, alignment and
//! offset, and each must equal Rust's.

use balbot_interfaces::wire::{
    state_flags, torque_flags, StateSample, TorqueCommand, STATE_TYPE_NAME, TORQUE_TYPE_NAME,
};
use std::collections::HashMap;
use std::mem::{align_of, offset_of, size_of};
use std::process::Command;

const PROGRAM: &str = r#"
#include <stdio.h>
#include <stddef.h>
#include <stdalign.h>
#include "balbot_wire.h"
#define F(T, f) printf(#T "." #f " %zu\n", offsetof(T, f));
int main(void) {
    printf("state.size %zu\nstate.align %zu\n", sizeof(balbot_state_sample), alignof(balbot_state_sample));
    printf("torque.size %zu\ntorque.align %zu\n", sizeof(balbot_torque_command), alignof(balbot_torque_command));
    F(balbot_state_sample, seq) F(balbot_state_sample, plant_time_ns) F(balbot_state_sample, publish_time_ns)
    F(balbot_state_sample, q) F(balbot_state_sample, eta) F(balbot_state_sample, alpha_dot)
    F(balbot_state_sample, period_ns) F(balbot_state_sample, flags) F(balbot_state_sample, reserved)
    F(balbot_torque_command, seq) F(balbot_torque_command, tau_nm) F(balbot_torque_command, receive_time_ns)
    F(balbot_torque_command, publish_time_ns) F(balbot_torque_command, alpha_d_rad)
    F(balbot_torque_command, e_alpha_rad) F(balbot_torque_command, e_eta_rad_s)
    F(balbot_torque_command, flags) F(balbot_torque_command, reserved)
    printf("state_type %s\ntorque_type %s\n", BALBOT_STATE_TYPE_NAME, BALBOT_TORQUE_TYPE_NAME);
    printf("flag.SAFE_MODE %u\nflag.SATURATED %u\nflag.FALLEN %u\nflag.DEADLINE_MISSED %u\nflag.LOCKSTEP %u\nflag.FINAL %u\nflag.SKIPPED %u\n",
        BALBOT_STATE_SAFE_MODE, BALBOT_STATE_SATURATED, BALBOT_STATE_FALLEN, BALBOT_STATE_DEADLINE_MISSED,
        BALBOT_STATE_LOCKSTEP, BALBOT_STATE_FINAL, BALBOT_STATE_SKIPPED);
    printf("flag.SINGULAR %u\nflag.INPUT_REJECTED %u\nflag.OUTPUT_INVALID %u\nflag.REINITIALISED %u\nflag.STOOD_DOWN %u\n",
        BALBOT_TORQUE_SINGULAR, BALBOT_TORQUE_INPUT_REJECTED, BALBOT_TORQUE_OUTPUT_INVALID,
        BALBOT_TORQUE_REINITIALISED, BALBOT_TORQUE_STOOD_DOWN);
    return 0;
}
"#;

#[test]
fn c_header_matches_the_rust_layout() {
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("layout.c");
    let exe = dir.path().join("layout");
    std::fs::write(&src, PROGRAM).unwrap();
    let docs = concat!(env!("CARGO_MANIFEST_DIR"), "/docs");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let o = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Werror", "-I", docs])
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(o.status.success(), "{cc} failed:\n{}", String::from_utf8_lossy(&o.stderr));
    let out = Command::new(&exe).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let c: HashMap<&str, &str> = text.lines().filter_map(|l| l.split_once(' ')).collect();
    let n = |k: &str| c.get(k).unwrap_or_else(|| panic!("{k} missing")).parse::<usize>().unwrap();

    assert_eq!(n("state.size"), size_of::<StateSample>());
    assert_eq!(n("state.align"), align_of::<StateSample>());
    assert_eq!(n("torque.size"), size_of::<TorqueCommand>());
    assert_eq!(n("torque.align"), align_of::<TorqueCommand>());
    let s = [
        ("seq", offset_of!(StateSample, seq)),
        ("plant_time_ns", offset_of!(StateSample, plant_time_ns)),
        ("publish_time_ns", offset_of!(StateSample, publish_time_ns)),
        ("q", offset_of!(StateSample, q)),
        ("eta", offset_of!(StateSample, eta)),
        ("alpha_dot", offset_of!(StateSample, alpha_dot)),
        ("period_ns", offset_of!(StateSample, period_ns)),
        ("flags", offset_of!(StateSample, flags)),
        ("reserved", offset_of!(StateSample, reserved)),
    ];
    for (f, off) in s {
        assert_eq!(n(&format!("balbot_state_sample.{f}")), off, "StateSample.{f}");
    }
    let t = [
        ("seq", offset_of!(TorqueCommand, seq)),
        ("tau_nm", offset_of!(TorqueCommand, tau_nm)),
        ("receive_time_ns", offset_of!(TorqueCommand, receive_time_ns)),
        ("publish_time_ns", offset_of!(TorqueCommand, publish_time_ns)),
        ("alpha_d_rad", offset_of!(TorqueCommand, alpha_d_rad)),
        ("e_alpha_rad", offset_of!(TorqueCommand, e_alpha_rad)),
        ("e_eta_rad_s", offset_of!(TorqueCommand, e_eta_rad_s)),
        ("flags", offset_of!(TorqueCommand, flags)),
        ("reserved", offset_of!(TorqueCommand, reserved)),
    ];
    for (f, off) in t {
        assert_eq!(n(&format!("balbot_torque_command.{f}")), off, "TorqueCommand.{f}");
    }
    assert_eq!(c["state_type"], STATE_TYPE_NAME);
    assert_eq!(c["torque_type"], TORQUE_TYPE_NAME);
    let flags = [
        ("SAFE_MODE", state_flags::SAFE_MODE),
        ("SATURATED", state_flags::SATURATED),
        ("FALLEN", state_flags::FALLEN),
        ("DEADLINE_MISSED", state_flags::DEADLINE_MISSED),
        ("LOCKSTEP", state_flags::LOCKSTEP),
        ("FINAL", state_flags::FINAL),
        ("SKIPPED", state_flags::SKIPPED),
        ("SINGULAR", torque_flags::SINGULAR),
        ("INPUT_REJECTED", torque_flags::INPUT_REJECTED),
        ("OUTPUT_INVALID", torque_flags::OUTPUT_INVALID),
        ("REINITIALISED", torque_flags::REINITIALISED),
        ("STOOD_DOWN", torque_flags::STOOD_DOWN),
    ];
    for (name, bit) in flags {
        assert_eq!(n(&format!("flag.{name}")), bit as usize, "flag {name}");
    }
}
