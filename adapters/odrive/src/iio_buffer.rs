//! The IMU through IIO's buffered interface: the kernel samples the
//! enabled channels on a trigger (the IMU's data-ready interrupt) into a
//! ring, read as whole scans from the character device `/dev/iio:deviceN`
//! — no sample lost between ticks, no three sysfs reads per tick. Set-up
//! (the kernel's ABI, `Documentation/ABI/testing/sysfs-bus-iio`): the
//! buffer disabled, each channel's `scan_elements/<ch>_en` set, the trigger
//! named in `trigger/current_trigger`, `buffer/length`, then
//! `buffer/enable`. A scan holds the enabled channels in `_index` order,
//! each as its `_type` says (`le:s16/16>>0`: little-endian, signed, 16
//! bits in 16, no shift), each aligned to its own size, the scan padded to
//! its largest. Each tick takes every scan waiting and keeps the newest.

use crate::iio::{calibration_of, find_device, parse_axis, FileName, IioConfig, ImuError, ImuSample, ImuSource};
use crate::os_error::OsError;
use balbot_wire::clock::monotonic_ns;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// `[imu.buffer]`: read scans from the character device.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BufferConfig {
    /// Where the device's character device is (`/dev`).
    #[serde(default = "default_dev_root")]
    pub dev_root: PathBuf,
    /// The trigger to sample on (`trigger/current_trigger`; unset: leave the driver's).
    #[serde(default)]
    pub trigger: Option<String>,
    /// Scans the kernel's ring holds.
    #[serde(default = "default_length")]
    pub length: u32,
}

fn default_dev_root() -> PathBuf {
    PathBuf::from("/dev")
}

fn default_length() -> u32 {
    64
}

/// A newest scan older than this is a stopped IMU [ns].
pub const STALE_SCAN_NS: u64 = 50_000_000;
/// How long set-up waits for the first scan.
const FIRST_SCAN_NS: u64 = 1_000_000_000;
/// The longest scan handled [bytes].
const MAX_SCAN: usize = 64;

/// A channel's storage in a scan (`[be|le]:[s|u]BITS/STORAGE[Xrepeat]>>SHIFT`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ScanType {
    pub big_endian: bool,
    pub signed: bool,
    pub bits: u32,
    pub storage_bits: u32,
    pub repeat: u32,
    pub shift: u32,
}

impl ScanType {
    /// Parse a `_type` file's text.
    pub fn parse(text: &str) -> Option<Self> {
        let (endian, rest) = text.trim().split_once(':')?;
        let big_endian = match endian {
            "be" => true,
            "le" => false,
            _ => return None,
        };
        let signed = match rest.as_bytes().first()? {
            b's' => true,
            b'u' => false,
            _ => return None,
        };
        let (sizes, shift) = rest[1..].split_once(">>")?;
        let (bits, storage) = sizes.split_once('/')?;
        let (storage, repeat) = match storage.split_once('X') {
            Some((s, r)) => (s, r.parse().ok()?),
            None => (storage, 1),
        };
        let t = Self {
            big_endian,
            signed,
            bits: bits.parse().ok()?,
            storage_bits: storage.parse().ok()?,
            repeat,
            shift: shift.parse().ok()?,
        };
        let sane = matches!(t.storage_bits, 8 | 16 | 32 | 64)
            && t.bits >= 1
            && t.bits + t.shift <= t.storage_bits
            && (1..=4).contains(&t.repeat);
        sane.then_some(t)
    }

    fn bytes(&self) -> usize {
        (self.storage_bits / 8) as usize
    }

    /// The value at the start of `b` (its first repeat).
    pub fn decode(&self, b: &[u8]) -> i64 {
        let n = self.bytes();
        let mut raw: u64 = 0;
        for i in 0..n {
            let byte = u64::from(b[if self.big_endian { i } else { n - 1 - i }]);
            raw = raw << 8 | byte;
        }
        raw >>= self.shift;
        let mask = if self.bits == 64 { u64::MAX } else { (1u64 << self.bits) - 1 };
        raw &= mask;
        if self.signed && self.bits < 64 && raw >> (self.bits - 1) & 1 == 1 {
            (raw | !mask) as i64
        } else {
            raw as i64
        }
    }
}

/// One enabled channel of a scan.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScanChannel {
    pub name: String,
    pub index: u32,
    pub kind: ScanType,
}

/// Where each enabled channel sits in a scan, and the scan's size.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScanLayout {
    /// (channel name, byte offset, type), in index order.
    pub channels: Vec<(String, usize, ScanType)>,
    pub size: usize,
}

impl ScanLayout {
    /// The kernel's rule: in `_index` order, each channel aligned to its
    /// size (storage × repeat), the scan padded to the largest.
    pub fn of(mut channels: Vec<ScanChannel>) -> Self {
        channels.sort_by_key(|c| c.index);
        let (mut at, mut largest) = (0usize, 1usize);
        let mut placed = Vec::new();
        for c in channels {
            // A repeated channel (X4: a quaternion) is one element of
            // storage × repeat bytes, aligned as such (the kernel's
            // `iio_compute_scan_bytes`).
            let size = c.kind.bytes() * c.kind.repeat as usize;
            at = at.div_ceil(size) * size;
            placed.push((c.name, at, c.kind));
            at += size;
            largest = largest.max(size);
        }
        Self { channels: placed, size: at.div_ceil(largest) * largest }
    }

    fn find(&self, name: &str) -> Option<(usize, ScanType)> {
        self.channels.iter().find(|c| c.0 == name).map(|c| (c.1, c.2))
    }
}

/// One of the three channels the adapter needs, placed in the scan.
#[derive(Debug, Clone, Copy)]
struct Placed {
    offset: usize,
    kind: ScanType,
    scale: f64,
    offset_counts: f64,
    sign: f64,
}

impl Placed {
    fn value(&self, scan: &[u8]) -> f64 {
        self.sign * (self.kind.decode(&scan[self.offset..]) as f64 + self.offset_counts) * self.scale
    }
}

/// An IIO device read through its buffer.
#[derive(Debug)]
pub struct IioBufferImu {
    fd: i32,
    dev: FileName,
    dir: PathBuf,
    scan_size: usize,
    pitch: Placed,
    forward: Placed,
    up: Placed,
    /// Bytes of a scan read so far (a read may end mid-scan).
    partial: [u8; MAX_SCAN],
    partial_len: usize,
    last: ImuSample,
    last_scan_ns: u64,
}

fn io_error(file: &Path) -> impl FnOnce(std::io::Error) -> ImuError + '_ {
    move |e| ImuError::Io { file: file.display().to_string().into(), cause: e.into() }
}

fn write_attr(path: &Path, value: &str) -> Result<(), ImuError> {
    std::fs::write(path, value).map_err(io_error(path))
}

fn read_attr(path: &Path) -> Result<String, ImuError> {
    std::fs::read_to_string(path).map(|s| s.trim().to_string()).map_err(io_error(path))
}

/// Every channel enabled in `scan_elements`, with its index and type.
fn enabled_channels(scan: &Path) -> Result<Vec<ScanChannel>, ImuError> {
    let mut out = Vec::new();
    let entries = std::fs::read_dir(scan).map_err(io_error(scan))?;
    for entry in entries {
        let path = entry.map_err(io_error(scan))?.path();
        let Some(name) = path.file_name().and_then(|n| n.to_str()).and_then(|n| n.strip_suffix("_en")) else {
            continue;
        };
        if read_attr(&path)? != "1" {
            continue;
        }
        let index_file = scan.join(format!("{name}_index"));
        let type_file = scan.join(format!("{name}_type"));
        let index_text = read_attr(&index_file)?;
        let index = index_text.parse().map_err(|_| ImuError::Scan {
            file: index_file.display().to_string(),
            reason: format!("`{index_text}` is not an index"),
        })?;
        let type_text = read_attr(&type_file)?;
        let kind = ScanType::parse(&type_text).ok_or_else(|| ImuError::Scan {
            file: type_file.display().to_string(),
            reason: format!("`{type_text}` is not a scan type this adapter reads (e.g. le:s16/16>>0)"),
        })?;
        out.push(ScanChannel { name: name.to_string(), index, kind });
    }
    Ok(out)
}

impl IioBufferImu {
    /// Bytes per scan of the channels enabled (the kernel's layout).
    pub fn scan_size(&self) -> usize {
        self.scan_size
    }

    /// Enable the three channels, start the buffer, wait for its first scan.
    pub fn open(cfg: &IioConfig, buffer: &BufferConfig) -> Result<Self, ImuError> {
        let dir = find_device(&cfg.root, &cfg.device)?;
        let scan = dir.join("scan_elements");
        write_attr(&dir.join("buffer/enable"), "0")?;
        let wanted =
            [("anglvel", &cfg.axes.pitch_gyro), ("accel", &cfg.axes.forward_accel), ("accel", &cfg.axes.up_accel)];
        let mut names = Vec::new();
        for (kind, axis) in wanted {
            let (letter, sign) = parse_axis(axis)?;
            let name = format!("in_{kind}_{letter}");
            write_attr(&scan.join(format!("{name}_en")), "1")?;
            names.push((kind, letter, name, sign));
        }
        if let Some(trigger) = &buffer.trigger {
            write_attr(&dir.join("trigger/current_trigger"), trigger)?;
        }
        write_attr(&dir.join("buffer/length"), &buffer.length.to_string())?;
        let layout = ScanLayout::of(enabled_channels(&scan)?);
        if layout.size > MAX_SCAN {
            return Err(ImuError::Scan {
                file: scan.display().to_string(),
                reason: format!(
                    "a scan of {} bytes (at most {MAX_SCAN}): disable the channels not needed",
                    layout.size
                ),
            });
        }
        let mut placed = Vec::new();
        for (kind, letter, name, sign) in names {
            let Some((offset, t)) = layout.find(&name) else {
                return Err(ImuError::Scan {
                    file: scan.display().to_string(),
                    reason: format!("{name} is not enabled"),
                });
            };
            placed.push(Placed {
                offset,
                kind: t,
                scale: calibration_of(&dir, kind, letter, "scale", 1.0)?,
                offset_counts: calibration_of(&dir, kind, letter, "offset", 0.0)?,
                sign,
            });
        }
        let dev_path = buffer.dev_root.join(dir.file_name().unwrap_or_default());
        let dev: FileName = dev_path.display().to_string().into();
        let c_path = std::ffi::CString::new(dev_path.as_os_str().as_encoded_bytes())
            .map_err(|_| ImuError::Scan { file: dev.to_string(), reason: "a NUL in the path".into() })?;
        write_attr(&dir.join("buffer/enable"), "1")?;
        // SAFETY: a NUL-terminated path; the descriptor is closed on drop.
        let fd = unsafe { libc::open(c_path.as_ptr(), libc::O_RDONLY | libc::O_NONBLOCK | libc::O_CLOEXEC) };
        if fd < 0 {
            let e = std::io::Error::last_os_error();
            let _ = write_attr(&dir.join("buffer/enable"), "0");
            return Err(ImuError::Io { file: dev, cause: e.into() });
        }
        let mut imu = Self {
            fd,
            dev,
            dir,
            scan_size: layout.size,
            pitch: placed[0],
            forward: placed[1],
            up: placed[2],
            partial: [0; MAX_SCAN],
            partial_len: 0,
            last: ImuSample::default(),
            last_scan_ns: 0,
        };
        let deadline = monotonic_ns() + FIRST_SCAN_NS;
        while imu.take_scans()? == 0 {
            if monotonic_ns() > deadline {
                return Err(ImuError::Scan {
                    file: imu.dev.to_string(),
                    reason: format!(
                        "no scan within {} ms of enabling the buffer (is a trigger set? [imu.buffer] trigger)",
                        FIRST_SCAN_NS / 1_000_000
                    ),
                });
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        Ok(imu)
    }

    /// Read every scan waiting; the newest becomes `last`. Returns how many.
    fn take_scans(&mut self) -> Result<usize, ImuError> {
        let mut buf = [0u8; 1024];
        let mut scans = 0;
        loop {
            // SAFETY: `buf` is ours; the descriptor is open and non-blocking.
            let n = unsafe { libc::read(self.fd, buf.as_mut_ptr().cast(), buf.len()) };
            if n < 0 {
                let e = std::io::Error::last_os_error();
                match e.raw_os_error() {
                    Some(libc::EAGAIN) => return Ok(scans),
                    Some(libc::EINTR) => continue,
                    _ => return Err(ImuError::Io { file: self.dev.clone(), cause: OsError::from(e) }),
                }
            }
            if n == 0 {
                return Ok(scans);
            }
            for &b in &buf[..n as usize] {
                self.partial[self.partial_len] = b;
                self.partial_len += 1;
                if self.partial_len == self.scan_size {
                    self.partial_len = 0;
                    scans += 1;
                    let scan = &self.partial[..self.scan_size];
                    self.last = ImuSample {
                        gyro_pitch_rad_s: self.pitch.value(scan),
                        accel_forward_m_s2: self.forward.value(scan),
                        accel_up_m_s2: self.up.value(scan),
                    };
                }
            }
            if scans > 0 {
                self.last_scan_ns = monotonic_ns();
            }
        }
    }
}

impl ImuSource for IioBufferImu {
    fn read(&mut self) -> Result<ImuSample, ImuError> {
        self.take_scans()?;
        let age_ns = monotonic_ns().saturating_sub(self.last_scan_ns);
        if age_ns > STALE_SCAN_NS {
            return Err(ImuError::Stale { device: self.dev.clone(), ms: age_ns / 1_000_000 });
        }
        Ok(self.last)
    }
}

impl Drop for IioBufferImu {
    fn drop(&mut self) {
        // SAFETY: the descriptor is ours and closed once.
        unsafe { libc::close(self.fd) };
        let _ = std::fs::write(self.dir.join("buffer/enable"), "0");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Worked by hand from the kernel's ABI document: the types and the
    /// placement of an MPU-6050-like scan, and the bytes of values.
    #[test]
    fn scan_types_and_layouts_as_the_kernel_defines_them() {
        let s16 = ScanType::parse("le:s16/16>>0").unwrap();
        assert_eq!(s16, ScanType { big_endian: false, signed: true, bits: 16, storage_bits: 16, repeat: 1, shift: 0 });
        assert_eq!(s16.decode(&[0x18, 0xfc]), -1000, "0xfc18 little-endian");
        let be12 = ScanType::parse("be:u12/16>>4").unwrap();
        assert_eq!(be12.decode(&[0xab, 0xcd]), 0xabc, "0xabcd big-endian, shifted by 4, 12 bits");
        let be12s = ScanType::parse("be:s12/16>>4").unwrap();
        assert_eq!(be12s.decode(&[0xff, 0xf0]), -1, "sign-extended from 12 bits");
        assert_eq!(ScanType::parse("le:s16/16X3>>0").map(|t| t.repeat), Some(3));
        for bad in ["le:s16/16", "xx:s16/16>>0", "le:q16/16>>0", "le:s17/16>>0", "le:s16/12>>0", "le:s12/16>>8"] {
            assert_eq!(ScanType::parse(bad), None, "{bad}");
        }
        // Three s16 accelerations (index 0..2), a u8 (index 3), the s64
        // timestamp (index 4): 0, 2, 4, then 6, the timestamp aligned to 8,
        // the scan 16 bytes.
        let ch =
            |name: &str, index, t: &str| ScanChannel { name: name.into(), index, kind: ScanType::parse(t).unwrap() };
        let layout = ScanLayout::of(vec![
            ch("in_timestamp", 4, "le:s64/64>>0"),
            ch("in_accel_x", 0, "le:s16/16>>0"),
            ch("in_accel_z", 2, "le:s16/16>>0"),
            ch("in_accel_y", 1, "le:s16/16>>0"),
            ch("in_temp", 3, "le:u8/8>>0"),
        ]);
        let at: Vec<(&str, usize)> = layout.channels.iter().map(|c| (c.0.as_str(), c.1)).collect();
        assert_eq!(at, [("in_accel_x", 0), ("in_accel_y", 2), ("in_accel_z", 4), ("in_temp", 6), ("in_timestamp", 8)]);
        assert_eq!(layout.size, 16);
        // A quaternion (4 × s16 = 8 bytes) after one s16: aligned to 8.
        let quat = ScanLayout::of(vec![ch("a", 0, "le:s16/16>>0"), ch("q", 1, "le:s16/16X4>>0")]);
        assert_eq!((quat.channels[1].1, quat.size), (8, 16));
        // Without the timestamp: 7 bytes, padded to 8 (the s16's alignment).
        let short = ScanLayout::of(vec![
            ch("a", 0, "le:s16/16>>0"),
            ch("b", 1, "le:s16/16>>0"),
            ch("c", 2, "le:s16/16>>0"),
            ch("d", 3, "le:u8/8>>0"),
        ]);
        assert_eq!(short.size, 8);
    }
}
