//! The adapter's backend against two simulated ODrive axes behind an
//! in-process bus (no wire timing): start-up, torque both ways, a drive
//! in error, a lost one.

use balbot_hardware::nalgebra::Vector2;
use balbot_hardware::Backend;
use balbot_model::state::q_index;
use balbot_model::RobotParams;
use balbot_odrive::backend::{OdriveBackend, STALE_ENCODER_NS};
use balbot_odrive::cansimple::{axis_state, Firmware};
use balbot_odrive::config::AdapterConfig;
use balbot_odrive::frame::CanFrame;
use balbot_odrive::iio::{ImuSample, ImuSource};
use balbot_odrive::transport::{CanTransport, TransportError};
use balbot_odrive_sim::axis::{SimAxis, SimAxisConfig};
use balbot_wire::clock::monotonic_ns;
use balbot_wire::drive_status;
use std::f64::consts::TAU;

/// Two simulated axes behind an in-process bus (no wire timing).
struct LocalBus {
    axes: [SimAxis; 2],
    inbox: std::collections::VecDeque<CanFrame>,
    /// Axes that stopped talking (a cut cable).
    silent: [bool; 2],
}

impl LocalBus {
    fn new(nodes: [u8; 2]) -> Self {
        let axis = |node| {
            SimAxis::new(SimAxisConfig {
                node,
                firmware: Firmware::V06,
                torque_limit_nm: 1.0,
                watchdog_timeout_ns: 50_000_000,
                heartbeat_period_ns: 10_000_000,
                encoder_period_ns: 1_000_000,
                torque_constant_nm_per_a: 0.1,
            })
        };
        Self { axes: [axis(nodes[0]), axis(nodes[1])], inbox: Default::default(), silent: [false; 2] }
    }

    fn run_to(&mut self, now: u64) {
        for (axis, silent) in self.axes.iter_mut().zip(self.silent) {
            let inbox = &mut self.inbox;
            axis.poll(now, |f| {
                if !silent {
                    inbox.push_back(f)
                }
            });
        }
    }
}

impl CanTransport for LocalBus {
    fn device(&self) -> balbot_odrive::transport::Device {
        "local".into()
    }
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        let now = monotonic_ns();
        for axis in &mut self.axes {
            if let Some(answer) = axis.on_frame(frame, now) {
                self.inbox.push_back(answer);
            }
        }
        Ok(())
    }
    fn recv(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, TransportError> {
        loop {
            self.run_to(monotonic_ns());
            if let Some(f) = self.inbox.pop_front() {
                return Ok(Some(f));
            }
            if monotonic_ns() >= deadline_ns {
                return Ok(None);
            }
            std::thread::sleep(std::time::Duration::from_micros(200));
        }
    }
}

struct Level;
impl ImuSource for Level {
    fn read(&mut self) -> Result<ImuSample, balbot_odrive::iio::ImuError> {
        Ok(ImuSample { gyro_pitch_rad_s: 0.0, accel_forward_m_s2: 0.0, accel_up_m_s2: 9.81 })
    }
}

fn backend(bus: LocalBus) -> OdriveBackend<LocalBus, Level> {
    let text = r#"
[bus]
transport = "slcan"
device = "local"
bitrate_bps = 1000000
[odrive]
firmware = "0.6"
torque_constant_nm_per_a = 0.1
gear_ratio = 2.0
request_iq = true
right = { node_id = 3, direction = 1 }
left = { node_id = 4, direction = -1 }
[imu]
device = "none"
"#;
    let cfg = AdapterConfig::parse(text, "test.toml").unwrap();
    OdriveBackend::new(cfg, RobotParams::preset("nxtway-gs").unwrap(), bus, Level)
}

#[test]
fn torque_reaches_both_axes_scaled_signed_and_reported_as_delivered() {
    let mut b = backend(LocalBus::new([3, 4]));
    b.configure(1_000_000).unwrap();
    b.activate().unwrap();
    assert!(b.transport_mut().axes.iter().all(|a| a.state == axis_state::CLOSED_LOOP_CONTROL));
    b.transport_mut().axes[0].set_motion(0.5, 1.0);
    std::thread::sleep(std::time::Duration::from_millis(3));
    let s = b.read(0).unwrap();
    // 0.5 motor turns through a 2:1 gear: a quarter wheel turn (+ the level body's pitch, 0).
    assert!((s.q[q_index::PHI1] - TAU / 4.0).abs() < 0.01, "{:?}", s.q);
    let applied = b.write(&Vector2::new(0.2, 0.1)).unwrap();
    assert_eq!(
        (b.transport_mut().axes[0].torque_nm(), b.transport_mut().axes[1].torque_nm()),
        (0.1, -0.05),
        "wheel torque / gear, signed"
    );
    assert_eq!(applied.tau_nm, Vector2::new(0.2, 0.1), "no Iq yet: what was sent");
    std::thread::sleep(std::time::Duration::from_millis(2));
    b.read(1).unwrap();
    let applied = b.write(&Vector2::new(0.2, 0.1)).unwrap();
    assert!((applied.tau_nm - Vector2::new(0.2, 0.1)).norm() < 1e-6, "from the measured Iq: {applied:?}");
    assert_eq!(b.drive_status(), 0);
}

#[test]
fn a_drive_in_error_is_not_armed_and_a_lost_one_faults_to_zero_torque() {
    let mut bus = LocalBus::new([3, 4]);
    bus.axes[1].error = 0x40;
    let e = backend(bus).configure(1_000_000).unwrap_err().to_string();
    assert!(e.contains("node 4") && e.contains("0x40") && e.contains("arms no drive in error"), "{e}");

    let mut b = backend(LocalBus::new([3, 5]));
    let e = b.configure(1_000_000).unwrap_err().to_string();
    assert!(e.contains("node(s) 4") && e.contains("heartbeat"), "the missing node is named: {e}");

    let mut b = backend(LocalBus::new([3, 4]));
    b.configure(1_000_000).unwrap();
    b.activate().unwrap();
    b.transport_mut().silent[1] = true;
    // The loop runs on (feeding node 3's watchdog) while node 4 is silent.
    let start = monotonic_ns();
    let mut tick = 0;
    while b.fault().is_none() && monotonic_ns() - start < 2_000_000_000 {
        b.read(tick).unwrap();
        b.write(&Vector2::new(0.2, 0.2)).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1));
        tick += 1;
    }
    // Its encoder estimates stop first: stale after STALE_ENCODER_NS.
    let lost_after_ns = monotonic_ns() - start;
    assert!(lost_after_ns >= STALE_ENCODER_NS, "not before the encoders are stale: {lost_after_ns} ns");
    assert_ne!(b.drive_status() & drive_status::FAULT, 0);
    assert!(b.fault().unwrap().cause.to_string().contains("node 4"), "{:?}", b.fault());
    b.write(&Vector2::new(0.2, 0.2)).unwrap();
    assert_eq!(b.transport_mut().axes[0].torque_nm(), 0.0, "a fault puts every drive to zero");
}
