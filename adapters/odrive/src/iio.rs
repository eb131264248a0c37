//! The robot's IMU through Linux IIO: the kernel's drivers for the usual
//! robot IMUs (MPU-6050, BMI088, LSM6DS*, ICM-20948) expose each gyro and
//! accelerometer channel under `/sys/bus/iio/devices/iio:deviceN/` as
//! `in_anglvel_{x,y,z}_raw` and `in_accel_{x,y,z}_raw`, with a `_scale`
//! (rad/s or m/s² per count; shared or per axis) and optionally an
//! `_offset`: value = (raw + offset) × scale. The device root is
//! configurable, so a test or the simulator serves a tree it writes itself.
//! Files are opened once; a read is three `pread`s into a stack buffer.

pub use crate::snippet::Snippet;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

/// Where the kernel puts IIO devices.
pub const DEFAULT_ROOT: &str = "/sys/bus/iio/devices";

/// What the tilt estimator needs of the IMU, in the body's frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// Pitch rate [rad/s].
    pub gyro_pitch_rad_s: f64,
    /// Specific force along the body's forward and up axes [m/s²].
    pub accel_forward_m_s2: f64,
    pub accel_up_m_s2: f64,
}

/// Why the IMU cannot be read.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ImuError {
    #[error("IIO: no device named `{name}` under {root} (found: {found})")]
    NoDevice { name: String, root: String, found: String },
    #[error("IIO {file}: {cause}")]
    Io { file: FileName, cause: crate::os_error::OsError },
    #[error("IIO {file}: `{text}` is not a number")]
    NotNumber { file: FileName, text: Snippet },
    #[error("IIO: axis `{0}`: use x, y or z, with an optional leading '-'")]
    Axis(String),
    #[error("IIO {file}: {reason}")]
    Scan { file: String, reason: String },
    #[error("IIO {device}: no scan for {ms} ms (the IMU or its trigger stopped)")]
    Stale { device: FileName, ms: u64 },
}

/// A file's name, shared by a channel and its errors: a read that fails
/// mid-run names it without allocating.
pub type FileName = std::sync::Arc<str>;

/// An IMU the adapter reads once per tick.
pub trait ImuSource {
    fn read(&mut self) -> Result<ImuSample, ImuError>;
}

impl ImuSource for Box<dyn ImuSource + Send> {
    fn read(&mut self) -> Result<ImuSample, ImuError> {
        (**self).read()
    }
}

/// The IMU `[imu]` names: through its buffer when `[imu.buffer]` is given,
/// else through sysfs.
pub fn open_imu(cfg: &IioConfig) -> Result<Box<dyn ImuSource + Send>, ImuError> {
    Ok(match &cfg.buffer {
        Some(buffer) => Box::new(crate::iio_buffer::IioBufferImu::open(cfg, buffer)?),
        None => Box::new(IioImu::open(cfg)?),
    })
}

/// Which IIO axis is which body axis, with its sign (`"x"`, `"-y"`, ...).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisMap {
    pub pitch_gyro: String,
    pub forward_accel: String,
    pub up_accel: String,
}

impl Default for AxisMap {
    fn default() -> Self {
        Self { pitch_gyro: "y".into(), forward_accel: "x".into(), up_accel: "z".into() }
    }
}

/// `[imu]` of the adapter's configuration.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IioConfig {
    /// The device's `name` file (e.g. `mpu6050`).
    pub device: String,
    /// The IIO devices directory.
    #[serde(default = "default_root")]
    pub root: PathBuf,
    #[serde(default)]
    pub axes: AxisMap,
    /// Read scans from the buffer's character device instead of sysfs.
    #[serde(default)]
    pub buffer: Option<crate::iio_buffer::BufferConfig>,
}

fn default_root() -> PathBuf {
    PathBuf::from(DEFAULT_ROOT)
}

/// One channel: its raw file and its calibration.
#[derive(Debug)]
struct Channel {
    raw: File,
    file: FileName,
    scale: f64,
    offset: f64,
    sign: f64,
}

impl Channel {
    fn read(&self) -> Result<f64, ImuError> {
        let raw = read_number(&self.raw, &self.file)?;
        Ok(self.sign * (raw + self.offset) * self.scale)
    }
}

/// An IIO device read through sysfs.
#[derive(Debug)]
pub struct IioImu {
    pitch: Channel,
    forward: Channel,
    up: Channel,
}

/// A sysfs number, read (and failed) without allocating.
fn read_number(file: &File, name: &FileName) -> Result<f64, ImuError> {
    let mut buf = [0u8; 64];
    let n = file.read_at(&mut buf, 0).map_err(|e| ImuError::Io { file: name.clone(), cause: e.into() })?;
    let text = std::str::from_utf8(&buf[..n]).unwrap_or("").trim();
    text.parse::<f64>().map_err(|_| ImuError::NotNumber { file: name.clone(), text: Snippet::of(text) })
}

fn name_of(path: &Path) -> FileName {
    path.display().to_string().into()
}

fn open(path: &Path) -> Result<File, ImuError> {
    File::open(path).map_err(|e| ImuError::Io { file: name_of(path), cause: e.into() })
}

/// The device directory whose `name` is `name`.
pub(crate) fn find_device(root: &Path, name: &str) -> Result<PathBuf, ImuError> {
    let io = |e: std::io::Error| ImuError::Io { file: name_of(root), cause: e.into() };
    let mut found = Vec::new();
    for entry in std::fs::read_dir(root).map_err(io)? {
        let dir = entry.map_err(io)?.path();
        let Ok(text) = std::fs::read_to_string(dir.join("name")) else { continue };
        if text.trim() == name {
            return Ok(dir);
        }
        found.push(text.trim().to_string());
    }
    Err(ImuError::NoDevice { name: name.into(), root: root.display().to_string(), found: found.join(", ") })
}

/// `"-y"` → ('y', −1).
pub(crate) fn parse_axis(axis: &str) -> Result<(char, f64), ImuError> {
    let (sign, letter) = match axis.strip_prefix('-') {
        Some(rest) => (-1.0, rest),
        None => (1.0, axis.strip_prefix('+').unwrap_or(axis)),
    };
    match letter {
        "x" | "y" | "z" => Ok((letter.chars().next().unwrap_or('x'), sign)),
        _ => Err(ImuError::Axis(axis.to_string())),
    }
}

/// A calibration value: per axis if the driver has it, else shared, else `default`.
pub(crate) fn calibration_of(dir: &Path, kind: &str, axis: char, what: &str, default: f64) -> Result<f64, ImuError> {
    for file in [format!("in_{kind}_{axis}_{what}"), format!("in_{kind}_{what}")] {
        let path = dir.join(&file);
        if path.exists() {
            return read_number(&open(&path)?, &name_of(&path));
        }
    }
    Ok(default)
}

fn channel(dir: &Path, kind: &str, axis: &str) -> Result<Channel, ImuError> {
    let (letter, sign) = parse_axis(axis)?;
    let path = dir.join(format!("in_{kind}_{letter}_raw"));
    Ok(Channel {
        raw: open(&path)?,
        file: name_of(&path),
        scale: calibration_of(dir, kind, letter, "scale", 1.0)?,
        offset: calibration_of(dir, kind, letter, "offset", 0.0)?,
        sign,
    })
}

impl IioImu {
    pub fn open(cfg: &IioConfig) -> Result<Self, ImuError> {
        let dir = find_device(&cfg.root, &cfg.device)?;
        Ok(Self {
            pitch: channel(&dir, "anglvel", &cfg.axes.pitch_gyro)?,
            forward: channel(&dir, "accel", &cfg.axes.forward_accel)?,
            up: channel(&dir, "accel", &cfg.axes.up_accel)?,
        })
    }
}

impl ImuSource for IioImu {
    fn read(&mut self) -> Result<ImuSample, ImuError> {
        Ok(ImuSample {
            gyro_pitch_rad_s: self.pitch.read()?,
            accel_forward_m_s2: self.forward.read()?,
            accel_up_m_s2: self.up.read()?,
        })
    }
}
