//! An IIO device tree written by a test or the hardware-in-the-loop
//! simulator, laid out as the kernel's (`iio:device0/name`,
//! `in_{anglvel,accel}_{x,y,z}_raw`, shared `_scale`), so the adapter reads
//! it through the same code as a real IMU. Each raw file is rewritten in
//! place with a fixed-width number, so a reader never sees half of one.
//! With [`FakeIio::with_buffer`] it also serves the buffered interface:
//! `scan_elements/` (every channel `le:s16/16>>0`, the timestamp
//! `le:s64/64>>0`), `buffer/enable` and `buffer/length`, and a FIFO standing
//! in for `/dev/iio:device0`, into which each reading goes as one scan of
//! the channels enabled when the buffer was (as the kernel latches them).

use balbot_odrive::iio::ImuSample;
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
    /// The FIFO's write end (opened read-write: it never blocks, and stays
    /// open while readers come and go), and the layout latched at enable.
    buffer: Option<(File, std::cell::RefCell<Option<ScanPlan>>)>,
}

/// (byte offset, scan element) of each enabled channel, then (the scan's
/// size, `usize::MAX`).
type ScanPlan = Vec<(usize, usize)>;

/// The scan elements the fake has: name, index (the kernel numbers the
/// gyro's axes first, then the accelerometer's, then the timestamp).
const SCAN_ELEMENTS: [(&str, usize); 7] = [
    ("in_anglvel_x", 0),
    ("in_anglvel_y", 1),
    ("in_anglvel_z", 2),
    ("in_accel_x", 3),
    ("in_accel_y", 4),
    ("in_accel_z", 5),
    ("in_timestamp", 6),
];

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
        Ok(Self { dir, gyro_y, accel_x, accel_z, buffer: None })
    }

    /// Serve the buffered interface too, the character device as a FIFO
    /// under `dev_root` (named as the device's directory).
    pub fn with_buffer(mut self, dev_root: &Path) -> std::io::Result<Self> {
        let scan = self.dir.join("scan_elements");
        std::fs::create_dir_all(&scan)?;
        std::fs::create_dir_all(self.dir.join("buffer"))?;
        std::fs::create_dir_all(self.dir.join("trigger"))?;
        for (name, index) in SCAN_ELEMENTS {
            std::fs::write(scan.join(format!("{name}_en")), "0\n")?;
            std::fs::write(scan.join(format!("{name}_index")), format!("{index}\n"))?;
            let kind = if name == "in_timestamp" { "le:s64/64>>0" } else { "le:s16/16>>0" };
            std::fs::write(scan.join(format!("{name}_type")), format!("{kind}\n"))?;
        }
        std::fs::write(self.dir.join("buffer/enable"), "0\n")?;
        std::fs::write(self.dir.join("buffer/length"), "2\n")?;
        std::fs::write(self.dir.join("trigger/current_trigger"), "\n")?;
        std::fs::create_dir_all(dev_root)?;
        let fifo = dev_root.join("iio:device0");
        let _ = std::fs::remove_file(&fifo);
        let c_path = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes())
            .map_err(|_| std::io::Error::from(std::io::ErrorKind::InvalidInput))?;
        // SAFETY: a NUL-terminated path.
        if unsafe { libc::mkfifo(c_path.as_ptr(), 0o600) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        use std::os::unix::fs::OpenOptionsExt;
        let end = std::fs::OpenOptions::new().read(true).write(true).custom_flags(libc::O_NONBLOCK).open(&fifo)?;
        self.buffer = Some((end, std::cell::RefCell::new(None)));
        Ok(self)
    }

    /// The layout of a scan while the buffer is enabled: (byte offset,
    /// element) of each enabled channel, and the scan's size last.
    fn layout(&self) -> Option<ScanPlan> {
        let enabled = std::fs::read_to_string(self.dir.join("buffer/enable")).ok()?;
        if enabled.trim() != "1" {
            return None;
        }
        let (mut at, mut largest, mut out) = (0usize, 1usize, Vec::new());
        for (i, (name, _)) in SCAN_ELEMENTS.iter().enumerate() {
            let on = std::fs::read_to_string(self.dir.join(format!("scan_elements/{name}_en"))).ok()?;
            if on.trim() != "1" {
                continue;
            }
            let size = if *name == "in_timestamp" { 8 } else { 2 };
            at = at.div_ceil(size) * size;
            out.push((at, i));
            at += size;
            largest = largest.max(size);
        }
        out.push((at.div_ceil(largest) * largest, usize::MAX));
        Some(out)
    }

    /// One scan of `counts` (per scan element) into the FIFO, if the buffer is enabled.
    fn push_scan(&self, counts: [i64; 7]) -> std::io::Result<()> {
        let Some((fifo, latched)) = &self.buffer else { return Ok(()) };
        let mut latched = latched.borrow_mut();
        if latched.is_none() {
            *latched = self.layout();
        } else if !std::fs::read_to_string(self.dir.join("buffer/enable")).is_ok_and(|t| t.trim() == "1") {
            *latched = None;
        }
        let Some(layout) = latched.as_ref() else { return Ok(()) };
        let mut scan = [0u8; 32];
        let size = layout.last().map_or(0, |l| l.0);
        for &(at, element) in &layout[..layout.len() - 1] {
            if SCAN_ELEMENTS[element].0 == "in_timestamp" {
                scan[at..at + 8].copy_from_slice(&counts[element].to_le_bytes());
            } else {
                let v = counts[element].clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16;
                scan[at..at + 2].copy_from_slice(&v.to_le_bytes());
            }
        }
        use std::io::Write;
        match (&*fifo).write(&scan[..size]) {
            // A full FIFO drops the scan, as the kernel's ring overruns.
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => Ok(()),
            other => other.map(|_| ()),
        }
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
        put(&self.accel_z, sample.accel_up_m_s2, ACCEL_SCALE)?;
        let counts = |v: f64, scale: f64| (v / scale).round() as i64;
        let now_ns = balbot_wire::clock::monotonic_ns() as i64;
        self.push_scan([
            0,
            counts(sample.gyro_pitch_rad_s, GYRO_SCALE),
            0,
            counts(sample.accel_forward_m_s2, ACCEL_SCALE),
            0,
            counts(sample.accel_up_m_s2, ACCEL_SCALE),
            now_ns,
        ])
    }
}
