//! The CAN bus behind one trait: SocketCAN (a robot's CAN interface) or
//! slcan over a serial device (a USB dongle, and the hardware-in-the-loop
//! tests' pseudo-terminal). Both are non-blocking file descriptors waited
//! on with `poll` until a CLOCK_MONOTONIC deadline, so the adapter's clock
//! never waits on the bus longer than it chose to.

use crate::frame::CanFrame;
use crate::slcan::{self, Line};
use balbot_wire::clock::monotonic_ns;
use std::ffi::CString;
use std::path::{Path, PathBuf};

/// A device's name, shared by the transport and its errors: an error on
/// the hot path (a dongle unplugged mid-run) names it without allocating.
pub type Device = std::sync::Arc<str>;

/// Why the bus failed.
#[derive(Debug, Clone, thiserror::Error)]
pub enum TransportError {
    /// (The OS error is in the message, not a source: said once.)
    #[error("{device}: {what}: {cause}")]
    Io { device: Device, what: &'static str, cause: crate::os_error::OsError },
    #[error("{device}: the device is gone (unplugged, or its other end closed)")]
    Gone { device: Device },
    #[error("{device}: another process has it open (a second adapter?): it is locked for one user at a time")]
    InUse { device: Device },
    #[error("{device}: {0}", device = .1)]
    Slcan(slcan::SlcanError, Device),
    #[error("{device}: the dongle did not answer `{command}` within {waited_ms} ms")]
    NoAnswer { device: Device, command: &'static str, waited_ms: u64 },
    #[error("{device}: the dongle refused `{command}` (BEL)")]
    Refused { device: Device, command: &'static str },
    #[error("{device}: slcan cannot set {bitrate_bps} bit/s (one of {rates:?})", rates = slcan::BITRATES_BPS)]
    Bitrate { device: Device, bitrate_bps: u32 },
}

/// A CAN bus as the adapter uses it.
pub trait CanTransport {
    /// The device, for messages (shared: naming it never allocates).
    fn device(&self) -> Device;
    /// Put `frame` on the bus (queued by the device; never waits for the wire).
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError>;
    /// The next frame from the bus; None once CLOCK_MONOTONIC passes `deadline_ns`.
    fn recv(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, TransportError>;
    /// Frames the device refused since the last call (a full queue, bus off).
    fn take_refusals(&mut self) -> u32 {
        0
    }
}

/// A bus chosen at run time (SocketCAN or slcan, by the configuration).
impl<T: CanTransport + ?Sized> CanTransport for Box<T> {
    fn device(&self) -> Device {
        (**self).device()
    }
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        (**self).send(frame)
    }
    fn recv(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, TransportError> {
        (**self).recv(deadline_ns)
    }
    fn take_refusals(&mut self) -> u32 {
        (**self).take_refusals()
    }
}

fn io<'a>(device: &'a Device, what: &'static str) -> impl FnOnce(std::io::Error) -> TransportError + 'a {
    move |cause| TransportError::Io { device: device.clone(), what, cause: cause.into() }
}

/// Wait until `fd` has `events` or `deadline_ns` passes; Ok(false) at the
/// deadline. A past deadline still asks once (what is there is taken).
fn poll_until(fd: i32, events: i16, deadline_ns: u64, device: &Device) -> Result<bool, TransportError> {
    loop {
        let left = deadline_ns.saturating_sub(monotonic_ns());
        let timeout = libc::timespec {
            tv_sec: (left / 1_000_000_000) as libc::time_t,
            tv_nsec: (left % 1_000_000_000) as libc::c_long,
        };
        let mut p = libc::pollfd { fd, events, revents: 0 };
        // SAFETY: one valid pollfd and timespec, no signal mask.
        let rc = unsafe { libc::ppoll(&mut p, 1, &timeout, std::ptr::null()) };
        if rc < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() == std::io::ErrorKind::Interrupted {
                continue;
            }
            return Err(io(device, "poll")(e));
        }
        if rc == 0 {
            return Ok(false);
        }
        if p.revents & (libc::POLLHUP | libc::POLLERR | libc::POLLNVAL) != 0 && p.revents & libc::POLLIN == 0 {
            return Err(TransportError::Gone { device: device.clone() });
        }
        return Ok(true);
    }
}

/// An owned file descriptor, closed on drop.
#[derive(Debug)]
struct Fd(i32);

impl Drop for Fd {
    fn drop(&mut self) {
        // SAFETY: the descriptor is ours and closed once.
        unsafe { libc::close(self.0) };
    }
}

/// slcan over a serial device (or one end of a pseudo-terminal).
#[derive(Debug)]
pub struct SlcanSerial {
    fd: Fd,
    device: Device,
    decoder: slcan::Decoder,
    /// Bytes read but not yet decoded.
    pending: [u8; 256],
    pending_at: usize,
    pending_len: usize,
    refusals: u32,
}

/// How long the dongle may take to answer a set-up command.
const SETUP_ANSWER_MS: u64 = 500;

impl SlcanSerial {
    /// Open `path` raw, set `bitrate_bps` and open the channel.
    pub fn open(path: &Path, bitrate_bps: u32) -> Result<Self, TransportError> {
        let device: Device = path.display().to_string().into();
        let code =
            slcan::bitrate_code(bitrate_bps).ok_or(TransportError::Bitrate { device: device.clone(), bitrate_bps })?;
        let c_path = CString::new(path.as_os_str().as_encoded_bytes())
            .map_err(|_| io(&device, "open")(std::io::Error::from(std::io::ErrorKind::InvalidInput)))?;
        // SAFETY: a valid NUL-terminated path; the flags are plain bits.
        let fd =
            unsafe { libc::open(c_path.as_ptr(), libc::O_RDWR | libc::O_NOCTTY | libc::O_NONBLOCK | libc::O_CLOEXEC) };
        if fd < 0 {
            return Err(io(&device, "open")(std::io::Error::last_os_error()));
        }
        let fd = Fd(fd);
        // One user at a time: a second adapter's `C` would close the first's
        // channel. The lock goes with the descriptor (and with a killed process).
        // SAFETY: flock on a descriptor we own.
        if unsafe { libc::flock(fd.0, libc::LOCK_EX | libc::LOCK_NB) } != 0 {
            let e = std::io::Error::last_os_error();
            if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
                return Err(TransportError::InUse { device });
            }
            return Err(io(&device, "locking the device")(e));
        }
        make_raw(fd.0).map_err(io(&device, "setting the line raw (termios)"))?;
        let mut bus = Self {
            fd,
            device,
            decoder: slcan::Decoder::default(),
            pending: [0; 256],
            pending_at: 0,
            pending_len: 0,
            refusals: 0,
        };
        // Close first: a dongle left open by a crashed process refuses `Sn`.
        bus.write_all(slcan::CLOSE)?;
        bus.drain_answers(20);
        bus.command(&slcan::bitrate_line(code), "S (bitrate)")?;
        bus.command(slcan::OPEN, "O (open)")?;
        Ok(bus)
    }

    fn write_all(&mut self, mut bytes: &[u8]) -> Result<(), TransportError> {
        let deadline = monotonic_ns() + 50_000_000;
        while !bytes.is_empty() {
            // SAFETY: `bytes` is valid for its length; the descriptor is ours.
            let n = unsafe { libc::write(self.fd.0, bytes.as_ptr().cast(), bytes.len()) };
            if n > 0 {
                bytes = &bytes[n as usize..];
                continue;
            }
            let e = std::io::Error::last_os_error();
            match e.raw_os_error() {
                Some(libc::EAGAIN) => {
                    if !poll_until(self.fd.0, libc::POLLOUT, deadline, &self.device)? {
                        return Err(io(&self.device, "write")(std::io::Error::from(std::io::ErrorKind::TimedOut)));
                    }
                }
                Some(libc::EINTR) => {}
                Some(libc::EIO | libc::ENXIO | libc::ENODEV) => {
                    return Err(TransportError::Gone { device: self.device.clone() })
                }
                _ => return Err(io(&self.device, "write")(e)),
            }
        }
        Ok(())
    }

    /// Read what the device has into `pending`; Ok(false) when nothing came by `deadline_ns`.
    fn fill(&mut self, deadline_ns: u64) -> Result<bool, TransportError> {
        if !poll_until(self.fd.0, libc::POLLIN, deadline_ns, &self.device)? {
            return Ok(false);
        }
        // SAFETY: `pending` is ours, 256 bytes; the descriptor is ours.
        let n = unsafe { libc::read(self.fd.0, self.pending.as_mut_ptr().cast(), self.pending.len()) };
        match n {
            0 => Err(TransportError::Gone { device: self.device.clone() }),
            n if n > 0 => {
                (self.pending_at, self.pending_len) = (0, n as usize);
                Ok(true)
            }
            _ => {
                let e = std::io::Error::last_os_error();
                match e.raw_os_error() {
                    Some(libc::EAGAIN | libc::EINTR) => Ok(true),
                    Some(libc::EIO | libc::ENXIO | libc::ENODEV) => {
                        Err(TransportError::Gone { device: self.device.clone() })
                    }
                    _ => Err(io(&self.device, "read")(e)),
                }
            }
        }
    }

    /// The next line the device sent, by `deadline_ns`.
    fn next_line(&mut self, deadline_ns: u64) -> Result<Option<Line>, TransportError> {
        loop {
            while self.pending_at < self.pending_len {
                let byte = self.pending[self.pending_at];
                self.pending_at += 1;
                match self.decoder.push(byte) {
                    Some(Ok(line)) => return Ok(Some(line)),
                    Some(Err(e)) => return Err(TransportError::Slcan(e, self.device.clone())),
                    None => {}
                }
            }
            if !self.fill(deadline_ns)? {
                return Ok(None);
            }
        }
    }

    /// Send a set-up command and wait for its answer.
    fn command(&mut self, line: &[u8], command: &'static str) -> Result<(), TransportError> {
        self.write_all(line)?;
        let deadline = monotonic_ns() + SETUP_ANSWER_MS * 1_000_000;
        loop {
            match self.next_line(deadline)? {
                Some(Line::Ok) => return Ok(()),
                Some(Line::Error) => return Err(TransportError::Refused { device: self.device.clone(), command }),
                Some(_) => {}
                None => {
                    return Err(TransportError::NoAnswer {
                        device: self.device.clone(),
                        command,
                        waited_ms: SETUP_ANSWER_MS,
                    })
                }
            }
        }
    }

    /// Drop whatever answers arrive within `ms`.
    fn drain_answers(&mut self, ms: u64) {
        let deadline = monotonic_ns() + ms * 1_000_000;
        while let Ok(Some(_)) = self.next_line(deadline) {}
    }
}

impl CanTransport for SlcanSerial {
    fn device(&self) -> Device {
        self.device.clone()
    }

    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        let mut line = [0u8; slcan::MAX_LINE];
        let n = slcan::encode_frame(frame, &mut line);
        self.write_all(&line[..n])
    }

    fn recv(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, TransportError> {
        loop {
            match self.next_line(deadline_ns)? {
                Some(Line::Frame(f)) => return Ok(Some(f)),
                Some(Line::Error) => self.refusals += 1,
                Some(_) => {}
                None => return Ok(None),
            }
        }
    }

    fn take_refusals(&mut self) -> u32 {
        std::mem::take(&mut self.refusals)
    }
}

/// Set `fd` raw: no echo, no line editing, no translation, 8 bits.
fn make_raw(fd: i32) -> std::io::Result<()> {
    // SAFETY: termios is plain data; tcgetattr fills it for a valid descriptor.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    // SAFETY: as above.
    if unsafe { libc::tcgetattr(fd, &mut t) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: `t` is a valid termios.
    unsafe { libc::cfmakeraw(&mut t) };
    // SAFETY: a valid descriptor and termios.
    if unsafe { libc::tcsetattr(fd, libc::TCSANOW, &t) } != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// A pseudo-terminal pair: the device a dongle would be (`path`, for the
/// adapter) and its other end (for the simulated bus), both raw.
#[derive(Debug)]
pub struct Pty {
    master: Fd,
    /// Held open while the pair lives: with no slave open, the master
    /// reads a hang-up before the adapter has opened `path`.
    _slave: Fd,
    pub path: PathBuf,
}

impl Pty {
    pub fn open() -> std::io::Result<Self> {
        let (mut master, mut slave) = (0, 0);
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: valid out-pointers; `name` has room for any pty path.
        let rc =
            unsafe { libc::openpty(&mut master, &mut slave, name.as_mut_ptr(), std::ptr::null(), std::ptr::null()) };
        if rc != 0 {
            return Err(std::io::Error::last_os_error());
        }
        let master = Fd(master);
        let slave = Fd(slave);
        make_raw(slave.0)?;
        make_raw(master.0)?;
        // SAFETY: openpty wrote a NUL-terminated path into `name`.
        let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) }.to_string_lossy().into_owned();
        Ok(Self { master, _slave: slave, path: PathBuf::from(path) })
    }

    /// The master's descriptor (the simulated bus's end).
    pub fn master_fd(&self) -> i32 {
        self.master.0
    }
}

/// SocketCAN's `struct can_frame` flag bits.
const CAN_RTR_FLAG: u32 = 0x4000_0000;
const CAN_EFF_FLAG: u32 = 0x8000_0000;
const CAN_ERR_FLAG: u32 = 0x2000_0000;
/// `sizeof(struct can_frame)`.
pub const SOCKETCAN_FRAME_BYTES: usize = 16;

/// `frame` as the kernel's `struct can_frame` (id in host order, DLC,
/// three pad bytes, eight data bytes).
pub fn to_socketcan(frame: &CanFrame) -> [u8; SOCKETCAN_FRAME_BYTES] {
    let mut out = [0u8; SOCKETCAN_FRAME_BYTES];
    let id = u32::from(frame.id) | if frame.rtr { CAN_RTR_FLAG } else { 0 };
    out[..4].copy_from_slice(&id.to_ne_bytes());
    out[4] = frame.len.min(8);
    out[8..].copy_from_slice(&frame.data);
    out
}

/// A `struct can_frame` as balbot's frame; None for error and extended frames.
pub fn from_socketcan(raw: &[u8; SOCKETCAN_FRAME_BYTES]) -> Option<CanFrame> {
    let id = u32::from_ne_bytes([raw[0], raw[1], raw[2], raw[3]]);
    if id & (CAN_EFF_FLAG | CAN_ERR_FLAG) != 0 || raw[4] > 8 {
        return None;
    }
    let mut data = [0u8; 8];
    data.copy_from_slice(&raw[8..]);
    Some(CanFrame { id: (id & 0x7ff) as u16, len: raw[4], data, rtr: id & CAN_RTR_FLAG != 0 })
}

/// A SocketCAN raw socket on one interface (`can0`).
#[derive(Debug)]
pub struct SocketCan {
    fd: Fd,
    device: Device,
}

impl SocketCan {
    /// Open a raw CAN socket bound to `interface`.
    pub fn open(interface: &str) -> Result<Self, TransportError> {
        let device: Device = interface.into();
        // SAFETY: plain integer arguments.
        let fd = unsafe {
            libc::socket(libc::PF_CAN, libc::SOCK_RAW | libc::SOCK_NONBLOCK | libc::SOCK_CLOEXEC, libc::CAN_RAW)
        };
        if fd < 0 {
            let e = std::io::Error::last_os_error();
            let what = if e.raw_os_error() == Some(libc::EAFNOSUPPORT) {
                "a CAN socket (this kernel has no SocketCAN: load `can` and `can-raw`, or use slcan)"
            } else {
                "a CAN socket"
            };
            return Err(io(&device, what)(e));
        }
        let fd = Fd(fd);
        let name = CString::new(interface)
            .map_err(|_| io(&device, "the interface name")(std::io::ErrorKind::InvalidInput.into()))?;
        // SAFETY: a valid NUL-terminated name.
        let index = unsafe { libc::if_nametoindex(name.as_ptr()) };
        if index == 0 {
            return Err(io(&device, "finding the interface")(std::io::Error::last_os_error()));
        }
        // SAFETY: sockaddr_can is plain data; zero is a valid start.
        let mut addr: libc::sockaddr_can = unsafe { std::mem::zeroed() };
        addr.can_family = libc::AF_CAN as libc::sa_family_t;
        addr.can_ifindex = index as libc::c_int;
        // SAFETY: `addr` is a valid sockaddr_can of the size given.
        let rc = unsafe {
            libc::bind(
                fd.0,
                (&addr as *const libc::sockaddr_can).cast(),
                std::mem::size_of::<libc::sockaddr_can>() as libc::socklen_t,
            )
        };
        if rc != 0 {
            return Err(io(&device, "binding to the interface")(std::io::Error::last_os_error()));
        }
        Ok(Self { fd, device })
    }
}

impl CanTransport for SocketCan {
    fn device(&self) -> Device {
        self.device.clone()
    }

    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        let raw = to_socketcan(frame);
        // SAFETY: `raw` is one whole struct can_frame.
        let n = unsafe { libc::write(self.fd.0, raw.as_ptr().cast(), raw.len()) };
        if n == raw.len() as isize {
            return Ok(());
        }
        let e = std::io::Error::last_os_error();
        match e.raw_os_error() {
            Some(libc::ENETDOWN | libc::ENODEV | libc::ENXIO) => {
                Err(TransportError::Gone { device: self.device.clone() })
            }
            _ => Err(io(&self.device, "write")(e)),
        }
    }

    fn recv(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, TransportError> {
        loop {
            let mut raw = [0u8; SOCKETCAN_FRAME_BYTES];
            // SAFETY: `raw` has room for one struct can_frame.
            let n = unsafe { libc::read(self.fd.0, raw.as_mut_ptr().cast(), raw.len()) };
            if n == raw.len() as isize {
                if let Some(frame) = from_socketcan(&raw) {
                    return Ok(Some(frame));
                }
                continue;
            }
            let e = std::io::Error::last_os_error();
            match e.raw_os_error() {
                Some(libc::EAGAIN | libc::EINTR) => {
                    if !poll_until(self.fd.0, libc::POLLIN, deadline_ns, &self.device)? {
                        return Ok(None);
                    }
                }
                Some(libc::ENETDOWN | libc::ENODEV | libc::ENXIO) => {
                    return Err(TransportError::Gone { device: self.device.clone() })
                }
                _ => return Err(io(&self.device, "read")(e)),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_round_trip_through_the_kernels_layout() {
        let f = CanFrame::new(0x2e, &[0, 0, 0x80, 0x3f]).unwrap();
        let raw = to_socketcan(&f);
        assert_eq!(u32::from_ne_bytes(raw[..4].try_into().unwrap()), 0x2e);
        assert_eq!((raw[4], &raw[8..12]), (4, &[0, 0, 0x80, 0x3f][..]));
        assert_eq!(from_socketcan(&raw), Some(f));
        let r = CanFrame::remote(0x34, 8).unwrap();
        assert_eq!(u32::from_ne_bytes(to_socketcan(&r)[..4].try_into().unwrap()), 0x34 | CAN_RTR_FLAG);
        assert_eq!(from_socketcan(&to_socketcan(&r)), Some(r));
        let mut err = [0u8; 16];
        err[..4].copy_from_slice(&(CAN_ERR_FLAG | 4).to_ne_bytes());
        assert_eq!(from_socketcan(&err), None, "error frames are not data");
    }

    #[test]
    fn where_the_kernel_has_no_can_the_socket_says_so() {
        match SocketCan::open("can0") {
            Ok(_) => println!("this kernel has SocketCAN and a can0"),
            Err(e) => {
                let said = e.to_string();
                println!("{said}");
                assert!(said.starts_with("can0: "), "the error names the interface: {said}");
            }
        }
    }

    /// The adapter's end of a pty, and a stand-in dongle on the other: set-up
    /// commands answered, a frame each way, a refusal counted, and a vanished
    /// device reported as gone.
    #[test]
    fn slcan_over_a_pseudo_terminal_sets_up_and_carries_frames() {
        let pty = Pty::open().unwrap();
        let master = pty.master_fd();
        let dongle = std::thread::spawn(move || {
            let mut decoder = slcan::Decoder::default();
            let mut seen = Vec::new();
            let mut buf = [0u8; 64];
            while seen.len() < 4 {
                // SAFETY: the master stays open until the test joins this thread.
                let n = unsafe { libc::read(master, buf.as_mut_ptr().cast(), buf.len()) };
                if n <= 0 {
                    std::thread::sleep(std::time::Duration::from_millis(1));
                    continue;
                }
                for &b in &buf[..n as usize] {
                    if let Some(Ok(line)) = decoder.push(b) {
                        seen.push(line);
                        let answer: &[u8] = match line {
                            Line::Frame(f) if f.id == 0x2e => b"z\rt021400000080\r\x07",
                            _ => b"\r",
                        };
                        // SAFETY: as above.
                        unsafe { libc::write(master, answer.as_ptr().cast(), answer.len()) };
                    }
                }
            }
            seen
        });
        let mut bus = SlcanSerial::open(&pty.path, 1_000_000).unwrap();
        let second = SlcanSerial::open(&pty.path, 1_000_000).unwrap_err();
        assert!(matches!(second, TransportError::InUse { .. }), "a second user is refused before it writes: {second}");
        bus.send(&crate::cansimple::set_input_torque(1, 1.0)).unwrap();
        let got = bus.recv(monotonic_ns() + 2_000_000_000).unwrap();
        assert_eq!(got, Some(CanFrame::new(0x021, &[0, 0, 0, 0x80]).unwrap()));
        assert_eq!(bus.recv(monotonic_ns() + 100_000_000).unwrap(), None);
        assert_eq!(bus.take_refusals(), 1, "the BEL after the frame");
        let seen = dongle.join().unwrap();
        assert_eq!(&seen[..3], &[Line::Close, Line::Bitrate(8), Line::Open]);
        drop(pty);
        let gone = bus.recv(monotonic_ns() + 1_000_000_000);
        assert!(matches!(gone, Err(TransportError::Gone { .. })), "{gone:?}");
    }
}
