//! The adapter's backend on the simulated rig, in one process: the rig as
//! its bus (frames in and out with the bus's timing), the IMU a fake IIO
//! tree written after each physics step. What the rig does is marked
//! [`sim`], so an allocation count can tell the adapter's own apart.

#![allow(dead_code)]

use balbot_model::Scenario;
use balbot_odrive::backend::OdriveBackend;
use balbot_odrive::cansimple::Firmware;
use balbot_odrive::config::AdapterConfig;
use balbot_odrive::frame::CanFrame;
use balbot_odrive::iio::{IioConfig, IioImu};
use balbot_odrive::transport::{CanTransport, Device, TransportError};
use balbot_odrive_sim::iio::FakeIio;
use balbot_odrive_sim::rig::{Rig, RigConfig};
use balbot_simulator::simulator::Simulator;
use balbot_wire::clock::monotonic_ns;
use std::cell::{Cell, RefCell};
use std::rc::Rc;

/// Run `f` as the simulated hardware's work, not the adapter's: an
/// allocation count puts it apart (`balbot_runtime::alloc_audit::upstream`).
pub fn sim<R>(f: impl FnOnce() -> R) -> R {
    balbot_runtime::alloc_audit::upstream(f)
}

/// The rig as the adapter's bus, in process; the IMU tree written after each step.
pub struct RigBus {
    pub rig: Rc<RefCell<Rig>>,
    pub imu: Rc<FakeIio>,
    inbox: std::collections::VecDeque<CanFrame>,
    device: Device,
    /// The dongle is unplugged: every call fails as a vanished device does.
    pub unplugged: Rc<Cell<bool>>,
    /// The IMU's driver stopped updating its files (a test writes them).
    pub imu_stopped: Rc<Cell<bool>>,
}

impl RigBus {
    fn run(&mut self) {
        let mut rig = self.rig.borrow_mut();
        let inbox = &mut self.inbox;
        if rig.run_to(monotonic_ns(), |f| inbox.push_back(f)) && !self.imu_stopped.get() {
            self.imu.write(&rig.imu()).unwrap();
        }
    }

    fn gone(&self) -> Result<(), TransportError> {
        match self.unplugged.get() {
            true => Err(TransportError::Gone { device: self.device.clone() }),
            false => Ok(()),
        }
    }
}

impl CanTransport for RigBus {
    fn device(&self) -> Device {
        self.device.clone()
    }
    fn send(&mut self, frame: &CanFrame) -> Result<(), TransportError> {
        self.gone()?;
        sim(|| self.rig.borrow_mut().host_frame(*frame, monotonic_ns()));
        Ok(())
    }
    fn recv(&mut self, deadline_ns: u64) -> Result<Option<CanFrame>, TransportError> {
        self.gone()?;
        loop {
            if let Some(f) = sim(|| {
                self.run();
                self.inbox.pop_front()
            }) {
                return Ok(Some(f));
            }
            if monotonic_ns() >= deadline_ns {
                return Ok(None);
            }
            std::thread::sleep(std::time::Duration::from_micros(50));
        }
    }
}

pub const CONFIG: &str = r#"
[bus]
transport = "slcan"
device = "rig"
bitrate_bps = 1000000
[odrive]
firmware = "0.6"
torque_constant_nm_per_a = 0.083
right = { node_id = 0, direction = 1 }
left = { node_id = 1, direction = -1 }
[imu]
device = "balbot-sim-imu"
"#;

/// The adapter on a rig of `scenario`, its IIO tree under `dir`; configured and armed.
pub struct OnRig {
    pub rig: Rc<RefCell<Rig>>,
    pub imu: Rc<FakeIio>,
    pub unplugged: Rc<Cell<bool>>,
    pub imu_stopped: Rc<Cell<bool>>,
    pub backend: OdriveBackend<RigBus, IioImu>,
}

pub fn on_rig(scenario: &Scenario, dir: &std::path::Path) -> OnRig {
    use balbot_hardware::Backend;
    let imu = Rc::new(FakeIio::create(dir, "balbot-sim-imu").unwrap());
    let rig_cfg = RigConfig {
        firmware: Firmware::V06,
        bitrate_bps: 1_000_000,
        nodes: [0, 1],
        directions: [1, -1],
        gear_ratio: 1.0,
        torque_constant_nm_per_a: 0.083,
        torque_limit_nm: 10.0,
        watchdog_timeout_ns: 20_000_000,
        heartbeat_period_ns: 100_000_000,
        encoder_period_ns: 1_000_000,
    };
    let rig = Rc::new(RefCell::new(Rig::new(rig_cfg, Simulator::for_scenario(scenario), monotonic_ns())));
    imu.write(&rig.borrow_mut().imu()).unwrap();
    let (unplugged, imu_stopped) = (Rc::new(Cell::new(false)), Rc::new(Cell::new(false)));
    let bus = RigBus {
        rig: Rc::clone(&rig),
        imu: Rc::clone(&imu),
        inbox: Default::default(),
        device: "rig".into(),
        unplugged: Rc::clone(&unplugged),
        imu_stopped: Rc::clone(&imu_stopped),
    };
    let mut cfg = AdapterConfig::parse(CONFIG, "test.toml").unwrap();
    cfg.imu = IioConfig { root: dir.into(), ..cfg.imu };
    let iio = IioImu::open(&cfg.imu).unwrap();
    let mut backend = OdriveBackend::new(cfg, scenario.robot, bus, iio);
    backend.configure(scenario.period_ns()).unwrap();
    backend.activate().unwrap();
    OnRig { rig, imu, unplugged, imu_stopped, backend }
}
