//! The systemd units in deploy/ are valid where systemd can check them:
//! `systemd-analyze verify` on copies whose binaries point at this build
//! reports nothing; a deliberately broken copy is reported (the check can
//! fail). Where systemd-analyze is not installed the test says so and
//! checks what it can without it.

mod common;

use std::path::Path;
use std::process::Command;

const UNITS: [&str; 2] = ["balbot-controller@.service", "balbot-plant@.service"];

fn units_dir() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/systemd"))
}

/// Copy the units into `dir` with their binaries at this build's.
fn install(dir: &Path, edit: impl Fn(String) -> String) {
    let bin = common::binary("balbot-plant").parent().unwrap().canonicalize().unwrap();
    for unit in UNITS {
        let text = std::fs::read_to_string(units_dir().join(unit)).unwrap();
        let text = text.replace("/usr/local/bin", bin.to_str().unwrap());
        std::fs::write(dir.join(unit), edit(text)).unwrap();
    }
}

/// What `systemd-analyze verify` says of both units for robot `robot0`.
fn verify(dir: &Path) -> Option<(bool, String)> {
    let args: Vec<String> =
        UNITS.iter().map(|u| dir.join(u.replace('@', "@robot0")).to_str().unwrap().to_string()).collect();
    let o = Command::new("systemd-analyze").args(["verify", "--man=no"]).args(&args).output().ok()?;
    Some((o.status.success(), String::from_utf8_lossy(&o.stderr).into_owned()))
}

#[test]
fn the_systemd_units_verify_and_a_broken_one_does_not() {
    for unit in UNITS {
        let text = std::fs::read_to_string(units_dir().join(unit)).unwrap();
        for key in [
            "Restart=on-failure",
            "LimitRTPRIO=",
            "LimitMEMLOCK=",
            "CPUAffinity=",
            "--instance %i",
            "User=balbot",
            "RuntimeDirectory=balbot",
            "BALBOT_ICEORYX2_CONFIG=/etc/balbot/iceoryx2.toml",
            "ExecStartPost=",
        ] {
            assert!(text.contains(key), "{unit} lacks {key}");
        }
    }
    let plant = std::fs::read_to_string(units_dir().join(UNITS[1])).unwrap();
    assert!(plant.contains("After=balbot-controller@%i.service"), "the plant starts after its controller");

    let dir = tempfile::tempdir().unwrap();
    install(dir.path(), |t| t);
    let Some((ok, said)) = verify(dir.path()) else {
        println!("systemd-analyze is not installed: only the keys were checked");
        return;
    };
    println!("systemd-analyze verify: {}", if said.is_empty() { "nothing to report" } else { &said });
    assert!(ok && said.trim().is_empty(), "the units do not verify:\n{said}");

    let broken = tempfile::tempdir().unwrap();
    install(broken.path(), |t| t.replace("Restart=on-failure", "Restart=sometimes"));
    let (_, said) = verify(broken.path()).unwrap();
    assert!(said.contains("sometimes"), "a broken unit must be reported:\n{said}");
}

/// The shipped iceoryx2 configuration is one iceoryx2 reads, and puts the
/// root in the units' runtime directory, not in shared /tmp.
#[test]
fn the_shipped_iceoryx2_config_puts_the_root_in_the_runtime_directory() {
    let file = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/deploy/balbot/iceoryx2.toml"));
    let config: iceoryx2::prelude::Config = toml::from_str(&std::fs::read_to_string(file).unwrap()).unwrap();
    assert_eq!(config.global.root_path().to_string(), "/run/balbot/iceoryx2/");
    assert_eq!(config.global.prefix, iceoryx2::prelude::Config::default().global.prefix);
}
