//! The ROS 2 messages the bridge speaks, as serde structures for CDR (the
//! field order is the `.msg` definitions'), with their rmw_zenoh type
//! names and Jazzy type hashes (RIHS01, as `ros2 interface` computes them;
//! `tests/zenoh_ros2.rs` checks each against an independent implementation).

use serde::{Deserialize, Serialize};

/// A message type: its DDS-mangled name and its type hash.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MsgType {
    /// `pkg::msg::dds_::Name_`.
    pub dds_name: &'static str,
    /// `RIHS01_<sha256>`.
    pub hash: &'static str,
}

pub const TWIST: MsgType = MsgType {
    dds_name: "geometry_msgs::msg::dds_::Twist_",
    hash: "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
};
pub const JOINT_STATE: MsgType = MsgType {
    dds_name: "sensor_msgs::msg::dds_::JointState_",
    hash: "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e",
};
pub const IMU: MsgType = MsgType {
    dds_name: "sensor_msgs::msg::dds_::Imu_",
    hash: "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
};
pub const ODOMETRY: MsgType = MsgType {
    dds_name: "nav_msgs::msg::dds_::Odometry_",
    hash: "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
};
pub const DIAGNOSTIC_ARRAY: MsgType = MsgType {
    dds_name: "diagnostic_msgs::msg::dds_::DiagnosticArray_",
    hash: "RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e",
};

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Time {
    pub sec: i32,
    pub nanosec: u32,
}

impl Time {
    /// From ns since the Unix epoch.
    pub fn from_ns(ns: u64) -> Self {
        Self { sec: (ns / 1_000_000_000) as i32, nanosec: (ns % 1_000_000_000) as u32 }
    }
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    pub stamp: Time,
    pub frame_id: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

impl Quaternion {
    /// Yaw `theta_rad` about z, then pitch `pitch_rad` about the body's y
    /// (a forward lean α > 0 tips the top towards +x).
    pub fn yaw_pitch(theta_rad: f64, pitch_rad: f64) -> Self {
        let (sy, cy) = (theta_rad / 2.0).sin_cos();
        let (sp, cp) = (pitch_rad / 2.0).sin_cos();
        Self { x: -sy * sp, y: cy * sp, z: sy * cp, w: cy * cp }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    pub linear: Vector3,
    pub angular: Vector3,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    pub header: Header,
    pub name: Vec<String>,
    pub position: Vec<f64>,
    pub velocity: Vec<f64>,
    pub effort: Vec<f64>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Imu {
    pub header: Header,
    pub orientation: Quaternion,
    pub orientation_covariance: [f64; 9],
    pub angular_velocity: Vector3,
    pub angular_velocity_covariance: [f64; 9],
    pub linear_acceleration: Vector3,
    pub linear_acceleration_covariance: [f64; 9],
}

/// A 6 × 6 covariance, row-major (serde derives arrays up to 32 only; CDR
/// writes a fixed array as its elements, which a tuple is).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Covariance6(pub [f64; 36]);

impl Default for Covariance6 {
    fn default() -> Self {
        Self([0.0; 36])
    }
}

impl Serialize for Covariance6 {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeTuple;
        let mut t = s.serialize_tuple(36)?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Covariance6 {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Covariance6;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("36 floats")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Covariance6, A::Error> {
                let mut c = [0.0; 36];
                for (i, v) in c.iter_mut().enumerate() {
                    *v = seq.next_element()?.ok_or_else(|| serde::de::Error::invalid_length(i, &self))?;
                }
                Ok(Covariance6(c))
            }
        }
        d.deserialize_tuple(36, Visit)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    pub pose: Pose,
    pub covariance: Covariance6,
}

#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    pub twist: Twist,
    pub covariance: Covariance6,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    pub header: Header,
    pub child_frame_id: String,
    pub pose: PoseWithCovariance,
    pub twist: TwistWithCovariance,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus` levels.
pub mod level {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

/// CDR, little-endian, with its encapsulation header (`00 01 00 00`): what
/// rmw_zenoh puts in a payload.
pub fn to_cdr<T: Serialize>(msg: &T) -> Vec<u8> {
    // Infinite: the messages are the bridge's own, bounded by their types.
    cdr::serialize::<_, _, cdr::CdrLe>(msg, cdr::Infinite).unwrap_or_default()
}

/// The message in a CDR payload (either byte order, by its header).
pub fn from_cdr<'de, T: Deserialize<'de>>(bytes: &[u8]) -> Result<T, String> {
    cdr::deserialize::<T>(bytes).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_twist_is_its_header_and_six_doubles() {
        let t = Twist {
            linear: Vector3 { x: 0.2, ..Default::default() },
            angular: Vector3 { z: -0.5, ..Default::default() },
        };
        let bytes = to_cdr(&t);
        assert_eq!(&bytes[..4], [0, 1, 0, 0]);
        assert_eq!(bytes.len(), 4 + 48);
        assert_eq!(&bytes[4..12], 0.2f64.to_le_bytes());
        assert_eq!(from_cdr::<Twist>(&bytes), Ok(t));
    }

    #[test]
    fn an_odometry_round_trips_with_its_covariances() {
        let mut o = Odometry { child_frame_id: "base_link".into(), ..Default::default() };
        o.header.frame_id = "odom".into();
        o.pose.covariance.0[35] = 0.25;
        o.twist.twist.linear.x = 0.1;
        assert_eq!(from_cdr::<Odometry>(&to_cdr(&o)), Ok(o));
    }

    #[test]
    fn the_yaw_pitch_quaternion_turns_then_leans() {
        let q = Quaternion::yaw_pitch(core::f64::consts::FRAC_PI_2, 0.0);
        assert!((q.z - 0.5f64.sqrt()).abs() < 1e-12 && (q.w - 0.5f64.sqrt()).abs() < 1e-12);
        let n = Quaternion::yaw_pitch(0.7, 0.1);
        assert!((n.x * n.x + n.y * n.y + n.z * n.z + n.w * n.w - 1.0).abs() < 1e-12);
        assert!(n.y > 0.0, "a forward lean is a positive pitch about y");
    }
}
