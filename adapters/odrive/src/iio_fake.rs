//! An IIO device tree written by a test or the hardware-in-the-loop
//! simulator, laid out as the kernel's (`iio:device0/name`,
//! `in_{anglvel,accel}_{x,y,z}_raw`, shared `_scale`), so the adapter reads
//! it through the same code as a real IMU. Each raw file is rewritten in
//! place with a fixed-width number, so a reader never sees half of one.

use crate::iio::ImuSample;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

/// The fake's resolution: 1 mrad/s and 1 mm/s² per count (an MPU-6050 at
/// ±250 °/s has 0.13 mrad/s per count).
pub const GYRO_SCALE: f64 = 0.001;
pub const ACCEL_SCALE: f64 = 0.001;
/// Width of a raw value, newline included.
const WIDTH: usize = 16;

/// The device the fake serves: pitch about y, forward along x, up along z.
#[derive(Debug)]
pub struct FakeIio {
    dir: PathBuf,
    gyro_y: File,
    accel_x: File,
    accel_z: File,
}

impl FakeIio {
    /// Create `root/iio:device0` named `name`, at rest (zero readings).
    pub fn create(root: &Path, name: &str) -> std::io::Result<Self> {
        let dir = root.join("iio:device0");
        std::fs::create_dir_all(&dir)?;
        std::fs::write(dir.join("name"), format!("{name}\n"))?;
        std::fs::write(dir.join("in_anglvel_scale"), format!("{GYRO_SCALE}\n"))?;
        std::fs::write(dir.join("in_accel_scale"), format!("{ACCEL_SCALE}\n"))?;
        let raw = |file: &str| -> std::io::Result<File> {
            let path = dir.join(file);
            std::fs::write(&path, format!("{:>w$}\n", 0, w = WIDTH - 1))?;
            std::fs::OpenOptions::new().write(true).open(path)
        };
        let (gyro_y, accel_x, accel_z) = (raw("in_anglvel_y_raw")?, raw("in_accel_x_raw")?, raw("in_accel_z_raw")?);
        for unused in ["in_anglvel_x_raw", "in_anglvel_z_raw", "in_accel_y_raw"] {
            raw(unused)?;
        }
        Ok(Self { dir, gyro_y, accel_x, accel_z })
    }

    /// The device's directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Serve `sample` (rounded to the fake's counts).
    pub fn write(&self, sample: &ImuSample) -> std::io::Result<()> {
        let put = |file: &File, value: f64, scale: f64| -> std::io::Result<()> {
            let counts = (value / scale).round().clamp(-1e12, 1e12) as i64;
            let mut text = [b' '; WIDTH];
            let mut n = counts.unsigned_abs();
            let mut at = WIDTH - 1;
            text[at] = b'\n';
            loop {
                at -= 1;
                text[at] = b'0' + (n % 10) as u8;
                n /= 10;
                if n == 0 {
                    break;
                }
            }
            if counts < 0 {
                text[at - 1] = b'-';
            }
            file.write_all_at(&text, 0)
        };
        put(&self.gyro_y, sample.gyro_pitch_rad_s, GYRO_SCALE)?;
        put(&self.accel_x, sample.accel_forward_m_s2, ACCEL_SCALE)?;
        put(&self.accel_z, sample.accel_up_m_s2, ACCEL_SCALE)
    }
}
