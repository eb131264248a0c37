//! Why the drives went into fault, as data: a fault is found on the
//! real-time path (a tick's checks, a failed read or write), so its cause
//! is built without allocating — numbers, and the device's or file's name
//! shared with the transport — and the message is written by a thread of
//! its own, off the loop.

use crate::iio::ImuError;
use crate::transport::{Device, TransportError};
use balbot_runtime::sink::{RecordSink, RecordWriter};

/// The first cause of a fault.
#[derive(Debug, Clone, Default)]
pub enum FaultCause {
    /// (The ring's empty slots.)
    #[default]
    None,
    /// The dongle refused `refused` frames within `window_ms`.
    Saturated {
        device: Device,
        refused: u32,
        window_ms: u64,
    },
    NoHeartbeat {
        node: u8,
        timeout_ms: u64,
    },
    AxisError {
        node: u8,
        error: u32,
        watchdog: bool,
    },
    LeftClosedLoop {
        node: u8,
        state: u8,
    },
    NoEncoder {
        node: u8,
        stale_ms: u64,
    },
    Bus(TransportError),
    Imu(ImuError),
}

impl std::fmt::Display for FaultCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::None => f.write_str("no fault"),
            Self::Saturated { device, refused, window_ms } => write!(
                f,
                "the CAN bus is saturated: {device} refused {refused} frames within {window_ms} ms (fewer frames \
                 per tick: request_iq = false, a slower encoder rate; or a higher bitrate)"
            ),
            Self::NoHeartbeat { node, timeout_ms } => {
                write!(f, "no heartbeat from ODrive node {node} for {timeout_ms} ms")
            }
            Self::AxisError { node, error, watchdog } => write!(
                f,
                "ODrive node {node} reports axis error {error:#x}{}",
                if *watchdog { " (its watchdog expired)" } else { "" }
            ),
            Self::LeftClosedLoop { node, state } => {
                write!(f, "ODrive node {node} left closed-loop control (state {state})")
            }
            Self::NoEncoder { node, stale_ms } => {
                write!(f, "no encoder estimates from ODrive node {node} for {stale_ms} ms")
            }
            Self::Bus(e) => write!(f, "the CAN bus failed: {e}"),
            Self::Imu(e) => write!(f, "the IMU failed: {e}"),
        }
    }
}

/// Prints each fault as it is found: `balbot-odrive: drives in fault: …`.
pub struct FaultWriter;

impl RecordWriter<FaultCause> for FaultWriter {
    fn write(&mut self, cause: &FaultCause) -> std::io::Result<()> {
        balbot_runtime::tell!("balbot-odrive: drives in fault: {cause}");
        Ok(())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// The ring the loop pushes faults into (a fault is told once: a few slots).
pub fn reporter() -> std::io::Result<RecordSink<FaultCause>> {
    RecordSink::spawn("balbot-odrive-faults", 4, FaultWriter)
}
