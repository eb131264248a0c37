//! The simulator's I/O: it plays the dongle on the pty's master end
//! (answering `Sn`, `O`, `C`, taking frames while open, writing the
//! drives' frames as slcan lines), runs the rig to the clock, and writes
//! the IMU's reading into the fake IIO tree after every physics step. Its
//! waits end at the rig's next event, so each frame reaches the other side
//! when its last bit would have passed on a real bus.

use crate::bus::BusCounts;
use crate::iio::FakeIio;
use crate::rig::Rig;
use balbot_odrive::frame::CanFrame;
use balbot_odrive::slcan::{self, Line};
use balbot_wire::clock::monotonic_ns;
use std::sync::atomic::{AtomicBool, Ordering};

/// The longest the loop sleeps without an event: the axes' cyclic
/// messages (1 ms at the fastest) are polled at least this often [ns].
const MAX_SLEEP_NS: u64 = 100_000;

/// The IMU's sampling period while the physics is held (before arming) [ns].
const IMU_PERIOD_NS: u64 = 1_000_000;

/// What the dongle side counted.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServeStats {
    pub frames_from_host: u64,
    pub frames_to_host: u64,
    /// Lines that were not slcan, and frames sent while the channel was closed.
    pub refused: u64,
    pub physics_steps: u64,
    /// When the host's first frame arrived, and what had been carried by
    /// then; when its last did, and what had been carried with it.
    pub first_from_host: Option<HostStart>,
    pub last_from_host: Option<HostStart>,
}

/// A moment of the host's traffic: the bus's counts then.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct HostStart {
    /// CLOCK_MONOTONIC [ns].
    pub at_ns: u64,
    /// The bus's counts, and the frames sent to the host, before it.
    pub bus: BusCounts,
    pub frames_to_host: u64,
}

impl HostStart {
    fn of(at_ns: u64, rig: &Rig, dongle: &Dongle) -> Self {
        Self { at_ns, bus: rig.bus().counts, frames_to_host: dongle.stats.frames_to_host }
    }
}

/// The dongle's end of the pty.
pub struct Dongle {
    fd: i32,
    decoder: slcan::Decoder,
    open: bool,
    bitrate_code: u8,
    pub stats: ServeStats,
}

impl Dongle {
    /// The master end `fd` (kept open by its owner), at the bus's `bitrate_code`.
    pub fn new(fd: i32, bitrate_code: u8) -> Self {
        Self { fd, decoder: slcan::Decoder::default(), open: false, bitrate_code, stats: ServeStats::default() }
    }

    fn write(&self, bytes: &[u8]) {
        let mut rest = bytes;
        while !rest.is_empty() {
            // SAFETY: `rest` is valid for its length; the descriptor is open.
            let n = unsafe { libc::write(self.fd, rest.as_ptr().cast(), rest.len()) };
            if n <= 0 {
                return; // the host is gone or not reading: the frame is lost, as on a bus
            }
            rest = &rest[n as usize..];
        }
    }

    /// A frame for the host, if the channel is open.
    pub fn to_host(&mut self, frame: &CanFrame) {
        if self.open {
            let mut line = [0u8; slcan::MAX_LINE];
            let n = slcan::encode_frame(frame, &mut line);
            self.write(&line[..n]);
            self.stats.frames_to_host += 1;
        }
    }

    /// Read what the host wrote; its frames go to `frame`, which says
    /// whether the bus took it (a refusal is answered with BEL, as a dongle
    /// whose transmit queue is full does).
    pub fn from_host(&mut self, mut frame: impl FnMut(CanFrame) -> bool) {
        let mut buf = [0u8; 512];
        loop {
            // SAFETY: `buf` is ours; the descriptor is open and non-blocking.
            let n = unsafe { libc::read(self.fd, buf.as_mut_ptr().cast(), buf.len()) };
            if n <= 0 {
                return;
            }
            for &b in &buf[..n as usize] {
                match self.decoder.push(b) {
                    Some(Ok(Line::Bitrate(code))) if !self.open && code == self.bitrate_code => self.write(b"\r"),
                    Some(Ok(Line::Open)) => {
                        self.open = true;
                        self.write(b"\r");
                    }
                    Some(Ok(Line::Close)) => {
                        self.open = false;
                        self.write(b"\r");
                    }
                    Some(Ok(Line::Frame(f))) if self.open => {
                        self.stats.frames_from_host += 1;
                        if frame(f) {
                            self.write(b"z\r");
                        } else {
                            self.stats.refused += 1;
                            self.write(b"\x07");
                        }
                    }
                    Some(Ok(Line::Other | Line::Ok)) => self.write(b"\r"),
                    Some(_) => {
                        self.stats.refused += 1;
                        self.write(b"\x07");
                    }
                    None => {}
                }
            }
        }
    }
}

/// A fault the simulator injects, at a time after the drives were armed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// The right axis reports a motor fault and disarms.
    AxisError,
    /// The left axis is cut off the bus (a broken cable): no heartbeat, no encoder.
    Cut,
    /// The serial link closes (the dongle unplugged).
    CloseLink,
}

/// `KIND@SECONDS`, e.g. `axis-error@2.5`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fault {
    pub kind: FaultKind,
    pub at_s: f64,
}

impl std::str::FromStr for Fault {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (kind, at) = s.split_once('@').ok_or_else(|| format!("`{s}`: KIND@SECONDS"))?;
        let kind = match kind {
            "axis-error" => FaultKind::AxisError,
            "cut" => FaultKind::Cut,
            "close-link" => FaultKind::CloseLink,
            other => return Err(format!("`{other}`: axis-error, cut or close-link")),
        };
        let at_s =
            at.parse::<f64>().ok().filter(|t| t.is_finite() && *t >= 0.0).ok_or_else(|| format!("`{at}`: seconds"))?;
        Ok(Self { kind, at_s })
    }
}

/// How serving ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Served {
    Stopped,
    /// A `close-link` fault: the caller closes the pty, then [`run_detached`].
    LinkClosed,
}

/// Serve until `stop` (or a `close-link` fault): the rig to the clock, the
/// dongle, the IMU, the faults at their times.
pub fn serve(
    rig: &mut Rig,
    dongle: &mut Dongle,
    imu: &FakeIio,
    stop: &AtomicBool,
    faults: &[Fault],
) -> std::io::Result<Served> {
    set_nonblocking(dongle.fd)?;
    let mut pending: Vec<Fault> = faults.to_vec();
    let mut last_imu_ns = 0;
    while !stop.load(Ordering::Relaxed) {
        if let Some(i) = pending.iter().position(|f| rig.t_s() >= f.at_s && rig.t_s() > 0.0) {
            let fault = pending.remove(i);
            balbot_runtime::tell!("balbot-odrive-sim: injecting {:?} at t = {:.3} s", fault.kind, rig.t_s());
            match fault.kind {
                FaultKind::AxisError => rig.inject_axis_error(0),
                FaultKind::Cut => rig.cut(1),
                FaultKind::CloseLink => return Ok(Served::LinkClosed),
            }
        }
        let now = monotonic_ns();
        // The host's traffic is measured from the bus's counts just before
        // its first frame to those just after its last.
        // (The snapshot before is needed only until the first frame.)
        let frames_before = dongle.stats.frames_from_host;
        let before = dongle.stats.first_from_host.is_none().then(|| HostStart::of(now, rig, dongle));
        dongle.from_host(|f| rig.host_frame(f, now));
        if dongle.stats.frames_from_host > frames_before {
            dongle.stats.first_from_host = dongle.stats.first_from_host.or(before);
            dongle.stats.last_from_host = Some(HostStart::of(now, rig, dongle));
        }
        let stepped = rig.run_to(monotonic_ns(), |f| dongle.to_host(&f));
        tell_new_errors(rig);
        if stepped {
            dongle.stats.physics_steps += 1;
        }
        // The IMU samples on its own clock, the robot on its stand or not.
        let now = monotonic_ns();
        if stepped || now >= last_imu_ns + IMU_PERIOD_NS {
            last_imu_ns = now;
            imu.write(&rig.imu())?;
        }
        let wake = rig.next_event_ns().min(monotonic_ns() + MAX_SLEEP_NS);
        wait_readable(dongle.fd, wake);
    }
    Ok(Served::Stopped)
}

/// The rig with no host (the link closed) until `stop`: the drives' watchdogs trip, the robot runs on.
pub fn run_detached(rig: &mut Rig, imu: &FakeIio, stop: &AtomicBool) -> std::io::Result<()> {
    while !stop.load(Ordering::Relaxed) {
        if rig.run_to(monotonic_ns(), |_| {}) {
            imu.write(&rig.imu())?;
        }
        tell_new_errors(rig);
        std::thread::sleep(std::time::Duration::from_nanos(MAX_SLEEP_NS));
    }
    Ok(())
}

/// Say which axes went into error since the last call, and why.
fn tell_new_errors(rig: &mut Rig) {
    for (node, error, silent_ns) in rig.new_errors(monotonic_ns()).into_iter().flatten().filter(|e| e.1 != 0) {
        let watchdog = error & balbot_odrive::cansimple::watchdog_error(rig.firmware()) != 0;
        let what = if watchdog { ": watchdog expired, the host silent for" } else { ", host silent for" };
        balbot_runtime::tell!(
            "balbot-odrive-sim: node {node}: axis error {error:#x}{what} {:.1} ms; its wheel gets no torque",
            silent_ns as f64 / 1e6
        );
    }
}

fn set_nonblocking(fd: i32) -> std::io::Result<()> {
    // SAFETY: fcntl on a descriptor the caller keeps open.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    // SAFETY: as above.
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags | libc::O_NONBLOCK) } < 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// Until `fd` is readable or CLOCK_MONOTONIC reaches `deadline_ns`.
fn wait_readable(fd: i32, deadline_ns: u64) {
    let left = deadline_ns.saturating_sub(monotonic_ns());
    if left == 0 {
        return;
    }
    let timeout = libc::timespec {
        tv_sec: (left / 1_000_000_000) as libc::time_t,
        tv_nsec: (left % 1_000_000_000) as libc::c_long,
    };
    let mut p = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
    // SAFETY: one valid pollfd and timespec.
    unsafe { libc::ppoll(&mut p, 1, &timeout, std::ptr::null()) };
}
