//! `balbot-odrive` refuses bad input before it opens the bus or any
//! shared memory, naming what was wrong, with exit status 2: a serial
//! device that is not there, a bitrate slcan cannot set, axes on one node,
//! a missing torque constant, a misspelt key of the IMU's buffer (an IMU
//! that is not there, or whose buffer is silent, is refused by name too:
//! `balbot-odrive`'s unit tests, `adapters/odrive/src/iio_buffer.rs`).

mod common;

use iceoryx2::prelude::*;
use std::process::Command;

const GOOD: &str = r#"
[bus]
transport = "slcan"
device = "DEVICE"
bitrate_bps = 1000000

[odrive]
firmware = "0.6"
torque_constant_nm_per_a = 0.083
right = { node_id = 0, direction = 1 }
left = { node_id = 1, direction = -1 }

[imu]
device = "mpu6050"
root = "IIO"
"#;

#[test]
fn bad_adapter_input_is_named_with_exit_2_before_any_drive_is_armed() {
    let dir = tempfile::tempdir().unwrap();
    let iio = dir.path().join("iio");
    std::fs::create_dir_all(&iio).unwrap();
    let good = GOOD.replace("IIO", iio.to_str().unwrap());
    let missing_device = dir.path().join("ttyACM9");
    let cases: Vec<(&str, String, Vec<String>)> = vec![
        (
            "a serial device that is not there",
            good.replace("DEVICE", missing_device.to_str().unwrap()),
            vec![missing_device.display().to_string(), "No such file".into()],
        ),
        (
            "a bitrate slcan cannot set",
            good.replace("bitrate_bps = 1000000", "bitrate_bps = 300000"),
            vec!["bus.bitrate_bps".into(), "slcan".into()],
        ),
        (
            "axes on one node",
            good.replace("left = { node_id = 1", "left = { node_id = 0"),
            vec!["odrive.left.node_id".into(), "same node".into()],
        ),
        (
            "no torque constant",
            good.replace("torque_constant_nm_per_a = 0.083\n", ""),
            vec!["torque_constant_nm_per_a".into()],
        ),
        (
            "a misspelt key of the IMU's buffer",
            format!("{good}\n[imu.buffer]\nlengh = 16\n"),
            vec!["lengh".into(), "imu.buffer".into()],
        ),
    ];
    for (what, text, named) in cases {
        let config = dir.path().join("odrive.toml");
        std::fs::write(&config, &text).unwrap();
        let inst = common::unique_instance("odrive-bad");
        let o = Command::new(common::binary("balbot-odrive"))
            .args(["hold-position-real", "--instance", &inst, "--duration", "1", "--config"])
            .arg(&config)
            .output()
            .unwrap();
        let said = common::stderr(&o);
        println!("{what}: {}", said.trim());
        assert_eq!(o.status.code(), Some(2), "{what}: {said}");
        for n in &named {
            assert!(said.contains(n.as_str()), "{what}: the message must name `{n}`: {said}");
        }
        let names = balbot_wire::services::ServiceNames::new(&inst).unwrap();
        let exists = ipc::Service::does_exist(
            &ServiceName::new(&names.state).unwrap(),
            balbot_wire::iceoryx::config().unwrap(),
            MessagingPattern::PublishSubscribe,
        )
        .unwrap();
        assert!(!exists, "{what}: no service was created");
    }
}
