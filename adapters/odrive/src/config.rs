//! `balbot-odrive`'s configuration file: the bus, the two axes, the IMU.
//! Read as every balbot file is (a regular file of at most 1 MiB, unknown
//! keys refused, errors naming the file and the key), and checked before
//! any device is opened.

use crate::cansimple::{Firmware, MAX_NODE_ID};
use crate::iio::IioConfig;
use crate::slcan;
use balbot_model::config::{parse_toml, read_config_text, ConfigError};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The fastest classic CAN bus [bit/s].
pub const MAX_BITRATE_BPS: u32 = 1_000_000;

/// How the host reaches the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TransportKind {
    /// A USB–CAN dongle speaking slcan on a serial device.
    Slcan,
    /// A Linux CAN interface (`can0`).
    Socketcan,
}

/// `[bus]`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    pub transport: TransportKind,
    /// slcan: the serial device; socketcan: the interface name.
    pub device: String,
    pub bitrate_bps: u32,
}

/// `[odrive.right]`, `[odrive.left]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisConfig {
    pub node_id: u8,
    /// +1 or −1: the motor's positive turn is the wheel's forward turn, or its reverse.
    pub direction: i8,
}

/// `[odrive]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OdriveConfig {
    pub firmware: Firmware,
    /// Motor torque per quadrature current [N·m/A] (for the delivered torque).
    pub torque_constant_nm_per_a: f64,
    /// Motor turns per wheel turn (1 for a direct-drive hub motor).
    #[serde(default = "one")]
    pub gear_ratio: f64,
    /// A drive whose heartbeat is older than this is lost [ms].
    #[serde(default = "default_heartbeat_timeout_ms")]
    pub heartbeat_timeout_ms: u64,
    /// Ask each axis for its measured current every tick (two frames more
    /// per tick), so the state reports the torque delivered, not commanded.
    #[serde(default)]
    pub request_iq: bool,
    pub right: AxisConfig,
    pub left: AxisConfig,
}

fn one() -> f64 {
    1.0
}

fn default_heartbeat_timeout_ms() -> u64 {
    300
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdapterConfig {
    pub bus: BusConfig,
    pub odrive: OdriveConfig,
    pub imu: IioConfig,
}

impl AdapterConfig {
    /// Read and check `path`.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::parse(&read_config_text(path)?, &path.display().to_string())
    }

    /// Parse and check `text`; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let cfg: Self = parse_toml(text, origin)?;
        cfg.check(origin)?;
        Ok(cfg)
    }

    fn check(&self, origin: &str) -> Result<(), ConfigError> {
        let err = |key: &str, reason: String| Err(ConfigError::new(origin, key, reason));
        let b = &self.bus;
        if b.bitrate_bps == 0 || b.bitrate_bps > MAX_BITRATE_BPS {
            return err(
                "bus.bitrate_bps",
                format!("{} is not a classic CAN bitrate (1..={MAX_BITRATE_BPS})", b.bitrate_bps),
            );
        }
        if b.transport == TransportKind::Slcan && slcan::bitrate_code(b.bitrate_bps).is_none() {
            return err("bus.bitrate_bps", format!("slcan sets only {:?}", slcan::BITRATES_BPS));
        }
        if b.device.is_empty() {
            return err("bus.device", "empty".into());
        }
        let o = &self.odrive;
        for (key, axis) in [("odrive.right", o.right), ("odrive.left", o.left)] {
            if axis.node_id > MAX_NODE_ID {
                return err(&format!("{key}.node_id"), format!("{} is more than {MAX_NODE_ID}", axis.node_id));
            }
            if axis.direction != 1 && axis.direction != -1 {
                return err(&format!("{key}.direction"), format!("{}: use 1 or -1", axis.direction));
            }
        }
        if o.right.node_id == o.left.node_id {
            return err("odrive.left.node_id", format!("the same node as the right axis ({})", o.right.node_id));
        }
        for (key, v) in
            [("odrive.torque_constant_nm_per_a", o.torque_constant_nm_per_a), ("odrive.gear_ratio", o.gear_ratio)]
        {
            if !(v.is_finite() && v > 0.0 && v < 1e6) {
                return err(key, format!("{v}: a positive finite number"));
            }
        }
        if !(10..=60_000).contains(&o.heartbeat_timeout_ms) {
            return err("odrive.heartbeat_timeout_ms", format!("{} ms: between 10 and 60000", o.heartbeat_timeout_ms));
        }
        Ok(())
    }

    /// The serial device of an slcan bus.
    pub fn serial_device(&self) -> PathBuf {
        PathBuf::from(&self.bus.device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub const EXAMPLE: &str = r#"
[bus]
transport = "slcan"
device = "/dev/ttyACM0"
bitrate_bps = 1000000

[odrive]
firmware = "0.6"
torque_constant_nm_per_a = 0.083
request_iq = true
right = { node_id = 0, direction = 1 }
left = { node_id = 1, direction = -1 }

[imu]
device = "mpu6050"
"#;

    #[test]
    fn the_example_reads_and_each_bad_value_is_named() {
        let cfg = AdapterConfig::parse(EXAMPLE, "odrive.toml").unwrap();
        assert_eq!(
            (cfg.odrive.firmware, cfg.odrive.gear_ratio, cfg.odrive.heartbeat_timeout_ms),
            (Firmware::V06, 1.0, 300)
        );
        assert_eq!(cfg.imu.root, PathBuf::from(crate::iio::DEFAULT_ROOT));
        for (from, to, key) in [
            ("bitrate_bps = 1000000", "bitrate_bps = 2000000", "bus.bitrate_bps"),
            ("bitrate_bps = 1000000", "bitrate_bps = 300000", "bus.bitrate_bps"),
            ("left = { node_id = 1", "left = { node_id = 0", "odrive.left.node_id"),
            ("left = { node_id = 1", "left = { node_id = 64", "odrive.left.node_id"),
            ("direction = -1", "direction = 2", "odrive.left.direction"),
            ("0.083", "-0.083", "odrive.torque_constant_nm_per_a"),
            ("firmware = \"0.6\"", "firmware = \"0.4\"", "odrive.firmware"),
            ("request_iq = true", "request_iq = true\nspeed = 3", "odrive.speed"),
        ] {
            let e = AdapterConfig::parse(&EXAMPLE.replace(from, to), "odrive.toml").unwrap_err();
            assert!(
                e.to_string().contains("odrive.toml") && e.key.contains(key.rsplit('.').next().unwrap()),
                "{to}: {e}"
            );
        }
    }
}
