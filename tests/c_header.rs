//! docs/balbot_wire.h describes the same bytes as interfaces/wire/src/samples.rs and
//! interfaces/wire/src/command.rs: a C program compiled against the header prints every
//! field's offset and size, every struct's size and alignment, every type
//! name and every constant, and each must equal Rust's. The comparison is shown to catch a changed field width
//! that keeps every offset (a `float alpha_dot`, padded) by its own negative case.

use balbot_wire::refusal;
use balbot_wire::services::{WIRE_ATTRIBUTE_KEY, WIRE_ATTRIBUTE_VALUE};
use balbot_wire::{
    command_flags, drive_status, motion_mode, state_flags, torque_flags, MotionCommand, StateSample, TorqueCommand,
    COMMAND_TYPE_NAME, FUTURE_TOLERANCE_NS, NO_COMMAND, STATE_TYPE_NAME, TORQUE_TYPE_NAME, WIRE_VERSION,
};
use std::collections::HashMap;
use std::mem::{align_of, offset_of, size_of, size_of_val};
use std::path::Path;
use std::process::Command;

/// (C struct, field) → (offset, size) in Rust.
macro_rules! fields {
    ($c:literal, $t:ty, [$($f:ident),* $(,)?]) => {{
        let v = <$t>::default();
        vec![$((concat!($c, ".", stringify!($f)), offset_of!($t, $f), size_of_val(&v.$f))),*]
    }};
}

fn rust_fields() -> Vec<(&'static str, usize, usize)> {
    let mut f = fields!(
        "balbot_state_sample",
        StateSample,
        [
            seq,
            plant_time_ns,
            publish_time_ns,
            q,
            eta,
            alpha_dot,
            period_ns,
            applied_seq,
            delivered_tau_nm,
            flags,
            drive_status
        ]
    );
    f.extend(fields!(
        "balbot_torque_command",
        TorqueCommand,
        [
            seq,
            tau_nm,
            receive_time_ns,
            publish_time_ns,
            alpha_d_rad,
            e_alpha_rad,
            e_eta_rad_s,
            flags,
            capped_commands,
            x_ref_m,
            y_ref_m,
            theta_ref_rad,
            v_ref_m_s,
            omega_ref_rad_s,
            rejected_commands,
            reserved
        ]
    ));
    f.extend(fields!(
        "balbot_motion_command",
        MotionCommand,
        [seq, publish_time_ns, start_plant_time_ns, mode, flags, v_m_s, omega_rad_s, x_m, y_m, theta_rad]
    ));
    f
}

/// (C macro, Rust value) of every numeric constant.
fn rust_constants() -> Vec<(&'static str, u64)> {
    vec![
        ("BALBOT_WIRE_VERSION", u64::from(WIRE_VERSION)),
        ("BALBOT_NO_COMMAND", NO_COMMAND),
        ("BALBOT_FUTURE_TOLERANCE_NS", FUTURE_TOLERANCE_NS),
        ("BALBOT_STATE_SAFE_MODE", state_flags::SAFE_MODE.into()),
        ("BALBOT_STATE_SATURATED", state_flags::SATURATED.into()),
        ("BALBOT_STATE_FALLEN", state_flags::FALLEN.into()),
        ("BALBOT_STATE_DEADLINE_MISSED", state_flags::DEADLINE_MISSED.into()),
        ("BALBOT_STATE_LOCKSTEP", state_flags::LOCKSTEP.into()),
        ("BALBOT_STATE_FINAL", state_flags::FINAL.into()),
        ("BALBOT_STATE_SKIPPED", state_flags::SKIPPED.into()),
        ("BALBOT_STATE_DEFINED", state_flags::DEFINED.into()),
        ("BALBOT_DRIVE_FAULT", drive_status::FAULT.into()),
        ("BALBOT_DRIVE_OVER_CURRENT", drive_status::OVER_CURRENT.into()),
        ("BALBOT_DRIVE_ENCODER_ERROR", drive_status::ENCODER_ERROR.into()),
        ("BALBOT_DRIVE_OVER_TEMPERATURE", drive_status::OVER_TEMPERATURE.into()),
        ("BALBOT_DRIVE_UNDER_VOLTAGE", drive_status::UNDER_VOLTAGE.into()),
        ("BALBOT_DRIVE_DEFINED", drive_status::DEFINED.into()),
        ("BALBOT_TORQUE_SINGULAR", torque_flags::SINGULAR.into()),
        ("BALBOT_TORQUE_INPUT_REJECTED", torque_flags::INPUT_REJECTED.into()),
        ("BALBOT_TORQUE_OUTPUT_INVALID", torque_flags::OUTPUT_INVALID.into()),
        ("BALBOT_TORQUE_REINITIALISED", torque_flags::REINITIALISED.into()),
        ("BALBOT_TORQUE_STOOD_DOWN", torque_flags::STOOD_DOWN.into()),
        ("BALBOT_TORQUE_MOTION", torque_flags::MOTION.into()),
        ("BALBOT_TORQUE_ZERO_TORQUE", torque_flags::ZERO_TORQUE.into()),
        ("BALBOT_TORQUE_DEFINED", torque_flags::DEFINED.into()),
        ("BALBOT_MOTION_HOLD", motion_mode::HOLD.into()),
        ("BALBOT_MOTION_VELOCITY", motion_mode::VELOCITY.into()),
        ("BALBOT_MOTION_POSE", motion_mode::POSE.into()),
        ("BALBOT_COMMAND_DEFINED", command_flags::DEFINED.into()),
        ("BALBOT_REFUSED_EVENT_ID_MAX", refusal::EVENT_ID_MAX as u64),
        ("BALBOT_REFUSED_MAX_NOTIFIERS", refusal::MAX_NOTIFIERS as u64),
        ("BALBOT_REFUSED_MAX_LISTENERS", refusal::MAX_LISTENERS as u64),
        ("BALBOT_REFUSED_MAX_NODES", refusal::MAX_NODES as u64),
        ("BALBOT_REFUSED_STATE", refusal::RefusedService::State as u64),
        ("BALBOT_REFUSED_TORQUE", refusal::RefusedService::Torque as u64),
        ("BALBOT_REFUSED_COMMAND", refusal::RefusedService::Command as u64),
        ("BALBOT_REFUSED_STATS", refusal::RefusedService::Stats as u64),
        ("BALBOT_REFUSED_TYPES", refusal::RefusalReason::Types as u64),
        ("BALBOT_REFUSED_ATTRIBUTES", refusal::RefusalReason::Attributes as u64),
        ("BALBOT_REFUSED_PUBLISHERS", refusal::RefusalReason::Publishers as u64),
    ]
}

/// The C program that prints what the header says, generated from the same
/// lists the Rust side is read from (so no field or constant is left out).
fn program() -> String {
    let mut body = String::from(
        "printf(\"state.size %zu\\nstate.align %zu\\n\", sizeof(balbot_state_sample), alignof(balbot_state_sample));\n\
         printf(\"torque.size %zu\\ntorque.align %zu\\n\", sizeof(balbot_torque_command), alignof(balbot_torque_command));\n\
         printf(\"command.size %zu\\ncommand.align %zu\\n\", sizeof(balbot_motion_command), alignof(balbot_motion_command));\n\
         printf(\"state_type %s\\ntorque_type %s\\ncommand_type %s\\n\", BALBOT_STATE_TYPE_NAME, BALBOT_TORQUE_TYPE_NAME, \
         BALBOT_COMMAND_TYPE_NAME);\n\
         printf(\"attribute %s=%s\\n\", BALBOT_WIRE_ATTRIBUTE_KEY, BALBOT_WIRE_ATTRIBUTE_VALUE);\n",
    );
    for (name, _, _) in rust_fields() {
        let (t, f) = name.split_once('.').unwrap();
        body.push_str(&format!("printf(\"{name} %zu %zu\\n\", offsetof({t}, {f}), sizeof((({t} *)0)->{f}));\n"));
    }
    for (c, _) in rust_constants() {
        body.push_str(&format!("printf(\"{c} %llu\\n\", (unsigned long long)({c}));\n"));
    }
    format!(
        "#include <stdio.h>\n#include <stddef.h>\n#include <stdalign.h>\n#include \"balbot_wire.h\"\n\
         int main(void) {{\n{body}return 0;\n}}\n"
    )
}

/// Compile the program against `header` and list every difference from Rust.
fn mismatches(header: &str) -> Vec<String> {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("balbot_wire.h"), header).unwrap();
    let (src, exe) = (dir.path().join("layout.c"), dir.path().join("layout"));
    std::fs::write(&src, program()).unwrap();
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    let o = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Werror", "-I"])
        .arg(dir.path())
        .arg(&src)
        .arg("-o")
        .arg(&exe)
        .output()
        .unwrap();
    assert!(o.status.success(), "{cc} failed:\n{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8(Command::new(&exe).output().unwrap().stdout).unwrap();
    let c: HashMap<&str, &str> = text.lines().filter_map(|l| l.split_once(' ')).collect();
    let mut bad = Vec::new();
    let mut expect = |key: &str, want: String| {
        let got = c.get(key).copied().unwrap_or("missing");
        if got != want {
            bad.push(format!("{key}: {got} in C, {want} in Rust"));
        }
    };
    expect("state.size", size_of::<StateSample>().to_string());
    expect("state.align", align_of::<StateSample>().to_string());
    expect("torque.size", size_of::<TorqueCommand>().to_string());
    expect("torque.align", align_of::<TorqueCommand>().to_string());
    expect("command.size", size_of::<MotionCommand>().to_string());
    expect("command.align", align_of::<MotionCommand>().to_string());
    expect("state_type", STATE_TYPE_NAME.to_string());
    expect("torque_type", TORQUE_TYPE_NAME.to_string());
    expect("command_type", COMMAND_TYPE_NAME.to_string());
    expect("attribute", format!("{WIRE_ATTRIBUTE_KEY}={WIRE_ATTRIBUTE_VALUE}"));
    for (name, offset, size) in rust_fields() {
        expect(name, format!("{offset} {size}"));
    }
    for (name, value) in rust_constants() {
        expect(name, value.to_string());
    }
    bad
}

fn header() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/balbot_wire.h")).unwrap()
}

#[test]
fn c_header_matches_the_rust_layout_field_by_field() {
    let bad = mismatches(&header());
    assert!(bad.is_empty(), "docs/balbot_wire.h differs from the Rust wire types:\n{}", bad.join("\n"));
    println!("{} fields and {} constants match", rust_fields().len(), rust_constants().len());
}

/// A field made narrower keeps every offset (padding fills the gap) and the
/// struct's size; the comparison still names it. So does a wrong constant.
#[test]
fn a_changed_field_width_or_constant_is_caught() {
    let narrowed = header().replace("    double alpha_dot; ", "    float alpha_dot;  ");
    assert_ne!(narrowed, header(), "the negative case must change the header");
    let bad = mismatches(&narrowed);
    assert_eq!(bad, vec!["balbot_state_sample.alpha_dot: 88 4 in C, 88 8 in Rust".to_string()]);
    let wrong = header().replace("#define BALBOT_WIRE_VERSION 3", "#define BALBOT_WIRE_VERSION 2");
    assert_ne!(wrong, header(), "the negative case must change the header");
    assert_eq!(mismatches(&wrong), vec!["BALBOT_WIRE_VERSION: 2 in C, 3 in Rust".to_string()]);
}
