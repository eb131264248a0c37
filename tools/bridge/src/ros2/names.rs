//! rmw_zenoh's conventions (Jazzy, `rmw_zenoh_cpp` 0.2): what makes a
//! Zenoh publisher a ROS 2 publisher.
//! - data on `<domain>/<topic without its leading '/'>/<type>/<type hash>`;
//! - a liveliness token per node (`NN`), publisher (`MP`) and subscription
//!   (`MS`): `@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<kind>/<enclave>/
//!   <namespace>/<node>[/<topic>/<type>/<hash>/<qos>]`, each name with its
//!   '/' as '%' (an empty one is "%");
//! - an attachment on every sample: its seq (i64 LE, from 1), its source
//!   time (i64 LE, ns since the epoch), its publisher's 16-byte GID as a
//!   sequence (length 16 as one byte, then the bytes): 33 bytes.

use super::msgs::MsgType;

/// The liveliness tokens' root.
pub const ADMIN_SPACE: &str = "@ros2_lv";
/// rmw_zenoh's QoS field for the default profile (reliable, volatile,
/// keep last 10): each setting empty where it is the default.
pub const DEFAULT_QOS: &str = "::,:,:,:,,";
/// Bytes of an attachment.
pub const ATTACHMENT_BYTES: usize = 33;

/// `/` as `%`; an empty name is `%`.
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".to_string()
    } else {
        name.replace('/', "%")
    }
}

/// Where a ROS 2 node lives: its domain, namespace and name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Node {
    pub domain_id: u32,
    /// `/` or `/robot0` (absolute).
    pub namespace: String,
    pub name: String,
}

impl Node {
    /// The fully qualified name of `topic` (relative to the namespace).
    pub fn topic(&self, topic: &str) -> String {
        let ns = self.namespace.trim_end_matches('/');
        format!("{ns}/{topic}")
    }

    /// The data key of `topic` of type `t`.
    pub fn data_key(&self, topic: &str, t: &MsgType) -> String {
        format!("{}/{}/{}/{}", self.domain_id, self.topic(topic).trim_start_matches('/'), t.dds_name, t.hash)
    }

    fn token_head(&self, zid: &str, node_id: u32, entity_id: u32, kind: &str) -> String {
        let ns = if self.namespace == "/" { "%".to_string() } else { mangle(&self.namespace) };
        format!("{ADMIN_SPACE}/{}/{zid}/{node_id}/{entity_id}/{kind}/%/{ns}/{}", self.domain_id, mangle(&self.name))
    }

    /// The node's own token (its entity id is its node id).
    pub fn node_token(&self, zid: &str, node_id: u32) -> String {
        self.token_head(zid, node_id, node_id, "NN")
    }

    /// A publisher's (`MP`) or subscription's (`MS`) token.
    pub fn endpoint_token(
        &self,
        zid: &str,
        node_id: u32,
        entity_id: u32,
        kind: &str,
        topic: &str,
        t: &MsgType,
    ) -> String {
        format!(
            "{}/{}/{}/{}/{DEFAULT_QOS}",
            self.token_head(zid, node_id, entity_id, kind),
            mangle(&self.topic(topic)),
            t.dds_name,
            t.hash
        )
    }
}

/// A sample's attachment, as rmw_zenoh writes and reads it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub seq: i64,
    pub source_time_ns: i64,
    pub gid: [u8; 16],
}

impl Attachment {
    pub fn to_bytes(&self) -> [u8; ATTACHMENT_BYTES] {
        let mut b = [0u8; ATTACHMENT_BYTES];
        b[..8].copy_from_slice(&self.seq.to_le_bytes());
        b[8..16].copy_from_slice(&self.source_time_ns.to_le_bytes());
        b[16] = 16;
        b[17..].copy_from_slice(&self.gid);
        b
    }

    /// None unless it is exactly that layout.
    pub fn from_bytes(b: &[u8]) -> Option<Self> {
        if b.len() != ATTACHMENT_BYTES || b[16] != 16 {
            return None;
        }
        let i64_at = |i: usize| i64::from_le_bytes(b[i..i + 8].try_into().unwrap_or_default());
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&b[17..]);
        Some(Self { seq: i64_at(0), source_time_ns: i64_at(8), gid })
    }
}

#[cfg(test)]
mod tests {
    use super::super::msgs::{JOINT_STATE, TWIST};
    use super::*;

    fn node(ns: &str) -> Node {
        Node { domain_id: 0, namespace: ns.to_string(), name: "balbot_bridge".to_string() }
    }

    #[test]
    fn keys_and_tokens_follow_rmw_zenoh() {
        let n = node("/");
        assert_eq!(n.data_key("cmd_vel", &TWIST), format!("0/cmd_vel/geometry_msgs::msg::dds_::Twist_/{}", TWIST.hash));
        assert_eq!(n.node_token("aa11", 0), "@ros2_lv/0/aa11/0/0/NN/%/%/balbot_bridge");
        assert_eq!(
            n.endpoint_token("aa11", 0, 3, "MP", "joint_states", &JOINT_STATE),
            format!("@ros2_lv/0/aa11/0/3/MP/%/%/balbot_bridge/%joint_states/sensor_msgs::msg::dds_::JointState_/{}/::,:,:,:,,", JOINT_STATE.hash)
        );
        let r = node("/robot0");
        assert_eq!(r.data_key("odom", &JOINT_STATE).split('/').nth(1), Some("robot0"));
        assert!(r.node_token("z", 1).ends_with("/NN/%/%robot0/balbot_bridge"));
    }

    #[test]
    fn an_attachment_is_33_bytes_and_round_trips() {
        let a = Attachment { seq: 7, source_time_ns: 1_700_000_000_123_456_789, gid: [9; 16] };
        let b = a.to_bytes();
        assert_eq!(b.len(), 33);
        assert_eq!(&b[..8], 7i64.to_le_bytes());
        assert_eq!(b[16], 0x10);
        assert_eq!(Attachment::from_bytes(&b), Some(a));
        assert_eq!(Attachment::from_bytes(&b[..32]), None);
    }
}
