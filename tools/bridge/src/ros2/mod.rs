//! `--ros2`: the bridge as a ROS 2 node over rmw_zenoh. `cmd_vel`
//! (`geometry_msgs/Twist`, the teleop_twist_keyboard convention) in,
//! screened and deadman-bound like any remote command; `joint_states`,
//! `imu`, `odom` and `diagnostics` out, at the telemetry rate (diagnostics
//! once a second). Conventions in [`names`], messages in [`msgs`].

pub mod msgs;
pub mod names;

use crate::bridge::{zerr, BridgeError};
use crate::message::RemoteCommand;
use balbot_model::motion::wrap_angle;
use balbot_wire::{drive_status, motion_mode, state_flags, MotionCommand, StateSample};
use msgs::*;
use names::{Attachment, Node};
use zenoh::handlers::FifoChannelHandler;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// Where the bridge's node lives in the ROS 2 graph.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ros2Options {
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u32,
    /// The node's namespace (absolute; `/` for none).
    pub namespace: String,
}

/// The wheel joints, in the wire's order (wheel 1 is the right one).
pub const JOINT_NAMES: [&str; 2] = ["wheel_right_joint", "wheel_left_joint"];
/// The node's name.
pub const NODE_NAME: &str = "balbot_bridge";
/// Frames of the odometry.
pub const ODOM_FRAME: &str = "odom";
pub const BASE_FRAME: &str = "base_link";
/// Diagnostics every this much plant time [ns].
const DIAGNOSTICS_PERIOD_NS: u64 = 1_000_000_000;

/// One ROS 2 publisher: its Zenoh publisher, its GID and its seq.
struct RosPublisher {
    publisher: Publisher<'static>,
    gid: [u8; 16],
    seq: i64,
}

impl RosPublisher {
    fn put(&mut self, cdr: Vec<u8>, source_time_ns: u64) -> bool {
        self.seq += 1;
        let a = Attachment { seq: self.seq, source_time_ns: source_time_ns as i64, gid: self.gid };
        self.publisher.put(cdr).attachment(a.to_bytes().to_vec()).wait().is_ok()
    }
}

/// The node: its tokens (alive while it is), publishers and subscription.
pub struct Ros2 {
    _tokens: Vec<LivelinessToken>,
    joint_states: RosPublisher,
    imu: RosPublisher,
    odom: RosPublisher,
    diagnostics: RosPublisher,
    cmd_vel: Option<Subscriber<FifoChannelHandler<Sample>>>,
    instance: String,
    /// The previous state sent: odometry's speeds are its differences.
    last: Option<StateSample>,
    next_diagnostics_ns: u64,
    /// cmd_vel samples that were no Twist with an rmw_zenoh attachment.
    pub malformed: u64,
}

impl Ros2 {
    /// Declare the node on `session`; `commands`: take `cmd_vel` too.
    pub fn open(session: &Session, o: &Ros2Options, instance: &str, commands: bool) -> Result<Self, BridgeError> {
        let node = Node { domain_id: o.domain_id, namespace: o.namespace.clone(), name: NODE_NAME.to_string() };
        let zid = session.zid().to_string();
        let mut tokens = Vec::new();
        let mut token = |key: String| -> Result<(), BridgeError> {
            tokens
                .push(session.liveliness().declare_token(key.clone()).wait().map_err(zerr("liveliness token", &key))?);
            Ok(())
        };
        token(node.node_token(&zid, 0))?;
        let mut entity = 0;
        let mut publisher = |topic: &str, t: &MsgType| -> Result<RosPublisher, BridgeError> {
            entity += 1;
            let key = node.data_key(topic, t);
            let publisher = session
                .declare_publisher(key.clone())
                .congestion_control(CongestionControl::Drop)
                .wait()
                .map_err(zerr("publisher", &key))?;
            token(node.endpoint_token(&zid, 0, entity, "MP", topic, t))?;
            Ok(RosPublisher { publisher, gid: rand::random(), seq: 0 })
        };
        let joint_states = publisher("joint_states", &JOINT_STATE)?;
        let imu = publisher("imu", &IMU)?;
        let odom = publisher("odom", &ODOMETRY)?;
        let diagnostics = publisher("diagnostics", &DIAGNOSTIC_ARRAY)?;
        let cmd_vel = if commands {
            let key = node.data_key("cmd_vel", &TWIST);
            let sub = session
                .declare_subscriber(key.clone())
                .with(zenoh::handlers::FifoChannel::new(64))
                .wait()
                .map_err(zerr("subscriber", &key))?;
            token(node.endpoint_token(&zid, 0, entity + 1, "MS", "cmd_vel", &TWIST))?;
            Some(sub)
        } else {
            None
        };
        Ok(Self {
            _tokens: tokens,
            joint_states,
            imu,
            odom,
            diagnostics,
            cmd_vel,
            instance: instance.to_string(),
            last: None,
            next_diagnostics_ns: 0,
            malformed: 0,
        })
    }

    /// A state the telemetry sends, measured at `stamp_ns` (CLOCK_REALTIME).
    pub fn state(&mut self, s: &StateSample, stamp_ns: u64) {
        let header = |frame: &str| Header { stamp: Time::from_ns(stamp_ns), frame_id: frame.to_string() };
        let joints = JointState {
            header: header(""),
            name: JOINT_NAMES.iter().map(|n| n.to_string()).collect(),
            position: vec![s.q[3], s.q[4]],
            velocity: s.eta.to_vec(),
            effort: s.delivered_tau_nm.to_vec(),
        };
        self.joint_states.put(to_cdr(&joints), stamp_ns);
        let (v_m_s, omega_rad_s) = self.speeds(s);
        let mut no_acceleration = [0.0; 9];
        // REP 145: -1 first marks a quantity the sensor does not give.
        no_acceleration[0] = -1.0;
        let imu = Imu {
            header: header(BASE_FRAME),
            orientation: Quaternion::yaw_pitch(s.q[2], s.q[5]),
            angular_velocity: Vector3 { x: 0.0, y: s.alpha_dot, z: omega_rad_s },
            linear_acceleration_covariance: no_acceleration,
            ..Default::default()
        };
        self.imu.put(to_cdr(&imu), stamp_ns);
        let odom = Odometry {
            header: header(ODOM_FRAME),
            child_frame_id: BASE_FRAME.to_string(),
            pose: PoseWithCovariance {
                pose: Pose {
                    position: Vector3 { x: s.q[0], y: s.q[1], z: 0.0 },
                    orientation: Quaternion::yaw_pitch(s.q[2], 0.0),
                },
                ..Default::default()
            },
            twist: TwistWithCovariance {
                twist: Twist {
                    linear: Vector3 { x: v_m_s, ..Default::default() },
                    angular: Vector3 { z: omega_rad_s, ..Default::default() },
                },
                ..Default::default()
            },
        };
        self.odom.put(to_cdr(&odom), stamp_ns);
        if s.plant_time_ns >= self.next_diagnostics_ns || s.plant_time_ns < self.last.map_or(0, |l| l.plant_time_ns) {
            self.diagnostic(s, stamp_ns);
            self.next_diagnostics_ns = s.plant_time_ns + DIAGNOSTICS_PERIOD_NS;
        }
        self.last = Some(*s);
    }

    /// Forward speed and yaw rate, from the previous state sent.
    fn speeds(&self, s: &StateSample) -> (f64, f64) {
        let Some(l) = self.last.filter(|l| s.plant_time_ns > l.plant_time_ns) else { return (0.0, 0.0) };
        let dt_s = (s.plant_time_ns - l.plant_time_ns) as f64 * 1e-9;
        let (dx, dy) = (s.q[0] - l.q[0], s.q[1] - l.q[1]);
        let v = (dx * s.q[2].cos() + dy * s.q[2].sin()) / dt_s;
        (v, wrap_angle(s.q[2] - l.q[2]) / dt_s)
    }

    fn diagnostic(&mut self, s: &StateSample, stamp_ns: u64) {
        let (level, message) = if s.has(state_flags::FALLEN) {
            (level::ERROR, "fallen")
        } else if s.drive_status & drive_status::FAULT != 0 {
            (level::ERROR, "drive fault")
        } else if s.has(state_flags::SAFE_MODE) {
            (level::WARN, "safe mode: the controller's answers are late or missing")
        } else {
            (level::OK, "balancing")
        };
        let kv = |k: &str, v: String| KeyValue { key: k.to_string(), value: v };
        let status = DiagnosticStatus {
            level,
            name: format!("balbot: {}", self.instance),
            message: message.to_string(),
            hardware_id: self.instance.clone(),
            values: vec![
                kv("plant_time_s", format!("{:.3}", s.plant_time_s())),
                kv("alpha_rad", format!("{:.5}", s.q[5])),
                kv("state_flags", format!("{:#x}", s.flags)),
                kv("drive_status", format!("{:#x}", s.drive_status)),
            ],
        };
        let array = DiagnosticArray {
            header: Header { stamp: Time::from_ns(stamp_ns), frame_id: String::new() },
            status: vec![status],
        };
        self.diagnostics.put(to_cdr(&array), stamp_ns);
    }

    /// Every `cmd_vel` waiting, as remote commands of their publishers (a
    /// differential base takes linear.x and angular.z; the rest is ignored).
    pub fn take_cmd_vel(&mut self, mut each: impl FnMut(RemoteCommand)) {
        let Some(sub) = &self.cmd_vel else { return };
        while let Ok(Some(sample)) = sub.try_recv() {
            let attachment = sample.attachment().and_then(|a| Attachment::from_bytes(&a.to_bytes()));
            let twist = from_cdr::<Twist>(&sample.payload().to_bytes());
            let (Some(a), Ok(t)) = (attachment, twist) else {
                self.malformed += 1;
                continue;
            };
            each(RemoteCommand {
                client_id: a.gid,
                command: MotionCommand {
                    seq: a.seq.max(0) as u64,
                    publish_time_ns: a.source_time_ns.max(0) as u64,
                    mode: motion_mode::VELOCITY,
                    v_m_s: t.linear.x,
                    omega_rad_s: t.angular.z,
                    ..Default::default()
                },
            });
        }
    }
}
