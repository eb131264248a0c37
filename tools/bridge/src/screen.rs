//! Remote commands screened before they reach the robot: a pure rule over
//! the bridge's clocks, given as arguments, so it is checked on scripted
//! timelines. What the link adds to the controller's own screening:
//! - each client's seq must increase (a duplicate or a reordering is dropped);
//! - a command must not arrive later than that client's fastest one by
//!   more than `max_age_ns` (the two machines' clocks need not agree: the
//!   offset between them cancels out, only the delay in transit is left);
//! - no planned goals (a start plant time would outlive the link);
//! - a rate limit per client (a token bucket);
//! - one remote commander at a time: another client takes over only after
//!   the commander has been silent for `takeover_ns`;
//! - the client that drove when the operator stopped the robot is no
//!   longer obeyed (as the controller does with a local commander).
//!
//! The values (finite, mode, flags, speeds within limits) are screened by
//! the controller's own rule ([`goal_of`]), so both agree.

use crate::message::{DropCounts, RemoteCommand};
use balbot_core::control::motion::intake::{goal_of, Rejection};
use balbot_model::motion::MotionLimits;

/// Clients remembered at once; the one silent longest is forgotten first.
pub const MAX_CLIENTS: usize = 16;

/// The screen's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScreenConfig {
    /// A command delayed more than this beyond its client's fastest is stale [ns].
    pub max_age_ns: u64,
    /// Commands per second a client may send, on average.
    pub rate_hz: f64,
    /// And in one burst.
    pub burst: f64,
    /// Silence after which another client may command [ns].
    pub takeover_ns: u64,
    /// Speeds beyond these are dropped.
    pub limits: MotionLimits,
}

impl ScreenConfig {
    /// 200 ms age, 50 commands/s in bursts of 20, takeover after 1 s.
    pub fn new(limits: MotionLimits) -> Self {
        Self { max_age_ns: 200_000_000, rate_hz: 50.0, burst: 20.0, takeover_ns: 1_000_000_000, limits }
    }
}

/// Why a command was dropped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drop {
    Invalid,
    OutOfRange,
    Duplicated,
    OutOfOrder,
    Stale,
    Planned,
    RateLimited,
    OtherCommander,
    Revoked,
}

#[derive(Debug, Clone, Copy)]
struct Client {
    id: [u8; 16],
    last_seq: u64,
    /// The smallest (arrival − sent) seen [ns]: transit plus the clocks' offset.
    fastest_ns: i128,
    tokens: f64,
    last_seen_ns: u64,
}

/// The screen's state: the clients it knows and what it dropped.
#[derive(Debug, Clone)]
pub struct Screen {
    config: ScreenConfig,
    clients: Vec<Client>,
    /// The client commanding now and when its last command was forwarded.
    commander: Option<([u8; 16], u64)>,
    /// Clients the operator's stop revoked (bounded: the oldest forgotten).
    revoked: Vec<[u8; 16]>,
    /// Drops by reason.
    pub dropped: DropCounts,
}

impl Screen {
    pub fn new(config: ScreenConfig) -> Self {
        Self {
            config,
            clients: Vec::with_capacity(MAX_CLIENTS),
            commander: None,
            revoked: Vec::with_capacity(MAX_CLIENTS),
            dropped: DropCounts::default(),
        }
    }

    /// Screen `rc`, which arrived at the bridge's CLOCK_MONOTONIC `now_ns`:
    /// Ok is a command to forward. Transit is measured against the
    /// bridge's monotonic clock (a step of its wall clock must not make
    /// every client stale); the offset to the client's clock cancels out.
    pub fn screen(&mut self, rc: &RemoteCommand, now_ns: u64) -> Result<(), Drop> {
        let verdict = self.judge(rc, now_ns);
        if let Err(d) = verdict {
            let c = &mut self.dropped;
            *match d {
                Drop::Invalid => &mut c.invalid,
                Drop::OutOfRange => &mut c.out_of_range,
                Drop::Duplicated => &mut c.duplicated,
                Drop::OutOfOrder => &mut c.out_of_order,
                Drop::Stale => &mut c.stale,
                Drop::Planned => &mut c.planned,
                Drop::RateLimited => &mut c.rate_limited,
                Drop::OtherCommander => &mut c.other_commander,
                Drop::Revoked => &mut c.revoked,
            } += 1;
        }
        verdict
    }

    /// The operator stopped the robot: the client commanding now is no
    /// longer obeyed (it must be restarted, as a new client, to drive again).
    pub fn revoke(&mut self) {
        let Some((id, _)) = self.commander.take() else { return };
        if self.revoked.len() == MAX_CLIENTS {
            self.revoked.remove(0);
        }
        self.revoked.push(id);
    }

    /// The client commanding now (as of `now_ns`) and its newest seq.
    pub fn commander(&self, now_ns: u64) -> Option<([u8; 16], u64)> {
        let (id, at) = self.commander?;
        let live = now_ns.saturating_sub(at) <= self.config.takeover_ns;
        let seq = self.clients.iter().find(|c| c.id == id).map_or(0, |c| c.last_seq);
        live.then_some((id, seq))
    }

    fn judge(&mut self, rc: &RemoteCommand, now_ns: u64) -> Result<(), Drop> {
        let cmd = &rc.command;
        goal_of(cmd, &self.config.limits).map_err(|r| match r {
            Rejection::OutOfRange => Drop::OutOfRange,
            _ => Drop::Invalid,
        })?;
        if cmd.start_plant_time_ns != 0 {
            return Err(Drop::Planned);
        }
        if self.revoked.contains(&rc.client_id) {
            return Err(Drop::Revoked);
        }
        let config = self.config;
        let transit_ns = i128::from(now_ns) - i128::from(cmd.publish_time_ns);
        let client = self.client(rc.client_id, transit_ns, now_ns);
        if cmd.seq == client.last_seq {
            return Err(Drop::Duplicated);
        }
        if cmd.seq < client.last_seq {
            return Err(Drop::OutOfOrder);
        }
        client.fastest_ns = client.fastest_ns.min(transit_ns);
        if transit_ns - client.fastest_ns > i128::from(config.max_age_ns) {
            return Err(Drop::Stale);
        }
        let elapsed_s = now_ns.saturating_sub(client.last_seen_ns) as f64 * 1e-9;
        client.tokens = (client.tokens + elapsed_s * config.rate_hz).min(config.burst);
        client.last_seen_ns = now_ns;
        if client.tokens < 1.0 {
            return Err(Drop::RateLimited);
        }
        client.tokens -= 1.0;
        client.last_seq = cmd.seq;
        if let Some((id, at)) = self.commander {
            if id != rc.client_id && now_ns.saturating_sub(at) <= config.takeover_ns {
                return Err(Drop::OtherCommander);
            }
        }
        self.commander = Some((rc.client_id, now_ns));
        Ok(())
    }

    /// The client `id`, remembered from now on (a new one has seen nothing:
    /// seq 0 is below any command's, and a full bucket).
    fn client(&mut self, id: [u8; 16], transit_ns: i128, now_ns: u64) -> &mut Client {
        if let Some(i) = self.clients.iter().position(|c| c.id == id) {
            return &mut self.clients[i];
        }
        if self.clients.len() == MAX_CLIENTS {
            let oldest = (0..self.clients.len()).min_by_key(|&i| self.clients[i].last_seen_ns).unwrap_or(0);
            self.clients.swap_remove(oldest);
        }
        self.clients.push(Client {
            id,
            last_seq: 0,
            fastest_ns: transit_ns,
            tokens: self.config.burst,
            last_seen_ns: now_ns,
        });
        let last = self.clients.len() - 1;
        &mut self.clients[last]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_model::motion::SANITY_LIMITS;
    use balbot_wire::{motion_mode, MotionCommand};

    const MS: u64 = 1_000_000;
    /// The client's clock is 5 s behind the bridge's: it must not matter.
    const SKEW: u64 = 5_000 * MS;

    fn cmd(client: u8, seq: u64, sent_ms: u64, v: f64) -> RemoteCommand {
        RemoteCommand {
            client_id: [client; 16],
            command: MotionCommand {
                seq,
                publish_time_ns: sent_ms * MS,
                mode: motion_mode::VELOCITY,
                v_m_s: v,
                ..Default::default()
            },
        }
    }

    /// Arrival `at_ms` on the bridge's clock, which is `SKEW` ahead of the client's.
    fn at(s: &mut Screen, rc: &RemoteCommand, at_ms: u64) -> Result<(), Drop> {
        s.screen(rc, at_ms * MS + SKEW)
    }

    fn screen() -> Screen {
        Screen::new(ScreenConfig::new(SANITY_LIMITS))
    }

    #[test]
    fn a_steady_client_passes_and_its_repeats_and_reorderings_do_not() {
        let mut s = screen();
        assert_eq!(at(&mut s, &cmd(1, 1, 1000, 0.2), 1002), Ok(()));
        assert_eq!(at(&mut s, &cmd(1, 2, 1100, 0.2), 1101), Ok(()));
        assert_eq!(at(&mut s, &cmd(1, 2, 1100, 0.2), 1150), Err(Drop::Duplicated));
        assert_eq!(at(&mut s, &cmd(1, 4, 1200, 0.2), 1201), Ok(()));
        assert_eq!(at(&mut s, &cmd(1, 3, 1150, 0.2), 1202), Err(Drop::OutOfOrder));
        assert_eq!((s.dropped.duplicated, s.dropped.out_of_order, s.dropped.total()), (1, 1, 2));
        assert_eq!(s.commander(1300 * MS + SKEW), Some(([1; 16], 4)));
    }

    #[test]
    fn a_command_held_up_in_transit_beyond_the_age_limit_is_stale() {
        let mut s = screen();
        assert_eq!(at(&mut s, &cmd(1, 1, 1000, 0.2), 1001), Ok(()));
        // Sent at 1100, arrives 250 ms later than the fastest transit (1 ms).
        assert_eq!(at(&mut s, &cmd(1, 2, 1100, 0.2), 1351), Err(Drop::Stale));
        assert_eq!(at(&mut s, &cmd(1, 3, 1400, 0.2), 1600), Ok(()), "199 ms late is in time");
        assert_eq!(s.dropped.stale, 1);
    }

    #[test]
    fn values_are_screened_by_the_controllers_rule() {
        let mut s = screen();
        assert_eq!(at(&mut s, &cmd(1, 1, 1000, f64::NAN), 1001), Err(Drop::Invalid));
        assert_eq!(at(&mut s, &cmd(1, 2, 1000, 11.0), 1001), Err(Drop::OutOfRange), "beyond 10 m/s");
        let mut unknown = cmd(1, 3, 1000, 0.1);
        unknown.command.mode = 7;
        assert_eq!(at(&mut s, &unknown, 1001), Err(Drop::Invalid));
        let mut flagged = cmd(1, 4, 1000, 0.1);
        flagged.command.flags = 1;
        assert_eq!(at(&mut s, &flagged, 1001), Err(Drop::Invalid));
        let mut planned = cmd(1, 5, 1000, 0.1);
        planned.command.start_plant_time_ns = 3_000 * MS;
        assert_eq!(at(&mut s, &planned, 1001), Err(Drop::Planned));
        assert_eq!(at(&mut s, &cmd(1, 6, 1000, 0.1), 1001), Ok(()), "a bad command does not use up the seq");
        assert_eq!((s.dropped.invalid, s.dropped.out_of_range, s.dropped.planned), (3, 1, 1));
    }

    #[test]
    fn a_flood_is_cut_to_the_rate_limit() {
        let mut s = screen();
        // 200 commands in 1 s (one every 5 ms): the burst of 20, then 50/s.
        let passed =
            (0..200u64).filter(|&i| at(&mut s, &cmd(1, i + 1, 1000 + 5 * i, 0.1), 1001 + 5 * i).is_ok()).count();
        assert!((65..=72).contains(&passed), "{passed} passed");
        assert_eq!(s.dropped.rate_limited as usize, 200 - passed);
        // Another client has its own bucket (though it may not command yet).
        assert_eq!(at(&mut s, &cmd(2, 1, 2000, 0.1), 2001), Err(Drop::OtherCommander));
    }

    #[test]
    fn a_second_client_takes_over_only_after_the_first_falls_silent() {
        let mut s = screen();
        assert_eq!(at(&mut s, &cmd(1, 1, 1000, 0.2), 1001), Ok(()));
        assert_eq!(at(&mut s, &cmd(2, 1, 1500, -0.2), 1501), Err(Drop::OtherCommander));
        assert_eq!(s.commander(1999 * MS + SKEW).map(|c| c.0), Some([1; 16]));
        assert_eq!(s.commander(2002 * MS + SKEW), None, "silent for more than 1 s");
        assert_eq!(at(&mut s, &cmd(2, 2, 2100, -0.2), 2101), Ok(()));
        assert_eq!(at(&mut s, &cmd(1, 2, 2200, 0.2), 2201), Err(Drop::OtherCommander));
    }

    #[test]
    fn the_operators_stop_revokes_the_client_that_drove_and_no_other() {
        let mut s = screen();
        assert_eq!(at(&mut s, &cmd(1, 1, 1000, 0.2), 1001), Ok(()));
        s.revoke();
        assert_eq!(at(&mut s, &cmd(1, 2, 1100, 0.2), 1101), Err(Drop::Revoked));
        assert_eq!(s.commander(1101 * MS + SKEW), None);
        assert_eq!(at(&mut s, &cmd(2, 1, 1200, 0.1), 1201), Ok(()), "another client may drive at once");
        assert_eq!(s.dropped.revoked, 1);
    }

    #[test]
    fn the_client_table_is_bounded() {
        let mut s = screen();
        for c in 0..40u8 {
            let _ = at(&mut s, &cmd(c, 1, 1000 + u64::from(c) * 2000, 0.1), 1001 + u64::from(c) * 2000);
        }
        assert_eq!(s.clients.len(), MAX_CLIENTS);
    }
}
