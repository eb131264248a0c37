//! The bridge's own messages: a remote command (client → bridge) and the
//! bridge's status (bridge → clients). `#[repr(C)]`, little-endian, no
//! padding, like the wire's samples (layouts in `docs/bridge.md`, pinned below).

use balbot_wire::MotionCommand;

/// Encoding schema of [`RemoteCommand`].
pub const REMOTE_COMMAND_SCHEMA: &str = "balbot::RemoteCommand::v1";
/// Encoding schema of [`BridgeStatus`].
pub const BRIDGE_STATUS_SCHEMA: &str = "balbot::BridgeStatus::v1";

/// One command from a remote client. 88 bytes.
///
/// `command.seq` is the client's own (strictly increasing per `client_id`),
/// `command.publish_time_ns` the client's CLOCK_REALTIME at sending (the
/// bridge compares it only with the same client's earlier commands, so the
/// two machines' clocks need not agree), `command.start_plant_time_ns` must
/// be 0: a planned goal would outlive the link that sent it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct RemoteCommand {
    /// Random per client session (a restarted client is a new client).
    pub client_id: [u8; 16],
    /// The command, in the wire's layout.
    pub command: MotionCommand,
}

/// Bits of [`BridgeStatus::flags`].
pub mod status_flags {
    /// The bridge forwards remote commands (`--allow-commands`).
    pub const COMMANDS_ENABLED: u32 = 1 << 0;
    /// A controller subscribes to the robot's command service.
    pub const CONTROLLER_LISTENING: u32 = 1 << 1;
    /// The robot's plant publishes states.
    pub const PLANT_PUBLISHING: u32 = 1 << 2;
}

/// Why the bridge dropped remote commands, counted since it started.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DropCounts {
    /// Not [`RemoteCommand`]'s size or schema.
    pub malformed: u64,
    /// Non-finite, an unknown mode, a flag this version does not define.
    pub invalid: u64,
    /// Speeds beyond the limits the bridge screens against.
    pub out_of_range: u64,
    /// A seq this client already sent.
    pub duplicated: u64,
    /// A seq below the client's newest.
    pub out_of_order: u64,
    /// Arrived later than the client's fastest command by more than the age limit.
    pub stale: u64,
    /// A start plant time (planned goals are not taken over the link).
    pub planned: u64,
    /// Beyond the client's rate limit.
    pub rate_limited: u64,
    /// Another client commands the robot.
    pub other_commander: u64,
    /// Commanding is off, or no controller listens.
    pub not_taken: u64,
    /// From a client that drove when the operator stopped the robot.
    pub revoked: u64,
}

impl DropCounts {
    /// Every dropped command.
    pub fn total(&self) -> u64 {
        self.malformed
            + self.invalid
            + self.out_of_range
            + self.duplicated
            + self.out_of_order
            + self.stale
            + self.planned
            + self.rate_limited
            + self.other_commander
            + self.not_taken
            + self.revoked
    }
}

/// The bridge's status, 5 times a second. 184 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct BridgeStatus {
    /// Counts up with every status.
    pub seq: u64,
    /// The bridge's CLOCK_REALTIME [ns].
    pub publish_time_ns: u64,
    /// [`status_flags`].
    pub flags: u32,
    /// The telemetry rate [Hz] (0: every state).
    pub telemetry_hz: u32,
    /// States, answers, stats and goals published on Zenoh.
    pub states_sent: u64,
    /// See `states_sent`.
    pub torques_sent: u64,
    /// See `states_sent`.
    pub stats_sent: u64,
    /// See `states_sent`.
    pub goals_sent: u64,
    /// Remote commands forwarded to the robot.
    pub forwarded: u64,
    /// Operator stops forwarded.
    pub stops: u64,
    /// The client whose commands are forwarded now (zero: none).
    pub commander_id: [u8; 16],
    /// Its newest forwarded seq (its own numbering).
    pub commander_seq: u64,
    /// Dropped commands, by reason.
    pub dropped: DropCounts,
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::mem::{offset_of, size_of};

    #[test]
    fn layouts_are_pinned() {
        assert_eq!(size_of::<RemoteCommand>(), 88);
        assert_eq!(offset_of!(RemoteCommand, command), 16);
        assert_eq!(size_of::<DropCounts>(), 88);
        assert_eq!(size_of::<BridgeStatus>(), 184);
        assert_eq!(offset_of!(BridgeStatus, commander_id), 72);
        assert_eq!(offset_of!(BridgeStatus, commander_seq), 88);
        assert_eq!(offset_of!(BridgeStatus, dropped), 96);
    }
}
