//! Whom a process obeys: the plant one controller, the controller one
//! plant. Each pins its peer's publisher — by the iceoryx2 publisher id
//! every sample carries as its origin — and a sample from any other is an
//! intruder's: counted, never acted on. The plant's watchdog then holds the
//! drives safe until its controller answers again; the controller answers
//! no intruder's state. A pure rule: the driver asks the services who is
//! there and whose child a process is, and hands the answers in
//! (`balbot_runtime::peer` does, for both processes).
//!
//! Pairing happens when the peer first shows up, and again only when the
//! pinned publisher is gone (its process died and iceoryx2 cleaned it up)
//! and the newcomer passes the rule:
//!
//! - [`PairRule::Siblings`] (what `balbot run` asks for): the newcomer's
//!   process has this process's own parent — the launcher, which starts
//!   and restarts both. A process started by anyone else never pairs.
//! - [`PairRule::Operator`] (a standalone process): the first peer pairs;
//!   after it is gone, a newcomer pairs only on the operator's word
//!   (SIGUSR1), since nothing else vouches for it.

use balbot_wire::PublisherInfo;

/// Who may pair with a process.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PairRule {
    /// Only a process with this one's own parent (the launcher's children).
    Siblings,
    /// The first peer; later ones on the operator's word.
    #[default]
    Operator,
}

/// What the driver knows of a newcomer when it asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Newcomer {
    pub publisher: PublisherInfo,
    /// Its process has this process's parent.
    pub sibling: bool,
}

/// The rule's verdict on a sample's publisher.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The paired peer's: to the tick core.
    Paired,
    /// Someone else's: counted, never acted on.
    Intruder,
}

/// The pairing and its rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pairing {
    rule: PairRule,
    pinned: Option<PublisherInfo>,
    /// Pairings after the first.
    repairs: u64,
    /// When a newcomer was last considered [ns].
    last_offer_ns: Option<u64>,
}

impl Pairing {
    pub fn new(rule: PairRule) -> Self {
        Self { rule, pinned: None, repairs: 0, last_offer_ns: None }
    }

    pub fn pinned(&self) -> Option<PublisherInfo> {
        self.pinned
    }

    pub fn repairs(&self) -> u64 {
        self.repairs
    }

    /// A sample from publisher `id`: is it the paired one's?
    pub fn judge(&self, id: u128) -> Verdict {
        match self.pinned {
            Some(p) if p.id == id => Verdict::Paired,
            _ => Verdict::Intruder,
        }
    }

    /// The peer connects: it pairs if the rule lets it.
    pub fn connect(&mut self, newcomer: Newcomer) -> bool {
        self.decide(newcomer, false, false)
    }

    /// A sample from `origin`, which [`Self::judge`] called an intruder's,
    /// at `now_ns`: pair with it when it is `listed` (the service's
    /// publisher now), the pinned one is gone (`pinned_present` says) and
    /// the rule lets it (`sibling` tells whose child it is; `consent`, the
    /// operator's word). Considered at most once per `interval_ns`, so a
    /// flood costs a compare per sample, and the sibling check (a `/proc`
    /// read in the driver) only when it can matter. Returns the newly
    /// paired publisher.
    #[allow(clippy::too_many_arguments)]
    pub fn offer(
        &mut self,
        origin: u128,
        listed: Option<PublisherInfo>,
        now_ns: u64,
        interval_ns: u64,
        pinned_present: impl FnOnce(u128) -> bool,
        sibling: impl FnOnce(PublisherInfo) -> bool,
        consent: bool,
    ) -> Option<PublisherInfo> {
        if self.last_offer_ns.is_some_and(|t| now_ns.saturating_sub(t) < interval_ns) {
            return None;
        }
        self.last_offer_ns = Some(now_ns);
        let candidate = listed.filter(|p| p.id == origin)?;
        if self.pinned.is_some_and(|p| pinned_present(p.id)) {
            return None;
        }
        let newcomer = Newcomer { publisher: candidate, sibling: sibling(candidate) };
        self.decide(newcomer, false, consent).then_some(candidate)
    }

    /// Offer `newcomer` the pairing: taken when nobody is paired yet or
    /// the pinned one is gone (`pinned_present` false), and the rule lets
    /// it (`operator_consents`: the operator re-armed). Returns whether it paired.
    fn decide(&mut self, newcomer: Newcomer, pinned_present: bool, operator_consents: bool) -> bool {
        let first = self.pinned.is_none();
        if !first && pinned_present {
            return false;
        }
        let allowed = match self.rule {
            PairRule::Siblings => newcomer.sibling,
            PairRule::Operator => first || operator_consents,
        };
        if allowed {
            if !first {
                self.repairs += 1;
            }
            self.pinned = Some(newcomer.publisher);
        }
        allowed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn newcomer(id: u128, sibling: bool) -> Newcomer {
        Newcomer { publisher: PublisherInfo { id, pid: Some(id as i32) }, sibling }
    }

    #[test]
    fn a_launched_plant_pairs_with_siblings_only_and_never_while_its_controller_lives() {
        let mut p = Pairing::new(PairRule::Siblings);
        assert!(!p.decide(newcomer(9, false), false, true), "a stranger first is refused");
        assert_eq!(p.judge(9), Verdict::Intruder);
        assert!(p.decide(newcomer(1, true), false, false));
        assert_eq!((p.judge(1), p.judge(2)), (Verdict::Paired, Verdict::Intruder));
        assert!(!p.decide(newcomer(2, true), true, true), "not while the pinned one is there");
        assert!(!p.decide(newcomer(3, false), false, true), "a stranger never, even with consent");
        assert!(p.decide(newcomer(4, true), false, false), "the launcher's restart pairs");
        assert_eq!((p.judge(1), p.judge(4), p.repairs()), (Verdict::Intruder, Verdict::Paired, 1));
    }

    #[test]
    fn a_standalone_plant_repairs_only_on_the_operators_word() {
        let mut p = Pairing::new(PairRule::Operator);
        assert!(p.decide(newcomer(1, false), false, false), "the first controller pairs");
        assert!(!p.decide(newcomer(2, false), false, false), "gone, but nobody vouched for the next");
        assert_eq!(p.judge(2), Verdict::Intruder);
        assert!(p.decide(newcomer(2, false), false, true), "the operator re-armed");
        assert_eq!(p.judge(2), Verdict::Paired);
    }

    #[test]
    fn a_flood_is_considered_once_per_interval_and_only_a_listed_newcomer_pairs() {
        let info = |id| PublisherInfo { id, pid: Some(id as i32) };
        let mut p = Pairing::new(PairRule::Siblings);
        assert!(p.connect(Newcomer { publisher: info(1), sibling: true }));
        // The pinned one gone, a sibling's samples arrive, a foreigner's too.
        let gone = |_| false;
        assert_eq!(p.offer(7, Some(info(2)), 1_000, 1_000, gone, |_| true, false), None, "not the listed one");
        assert_eq!(p.offer(2, Some(info(2)), 1_500, 1_000, gone, |_| true, false), None, "within the interval");
        let mut asked = 0;
        let paired = p.offer(
            2,
            Some(info(2)),
            2_000,
            1_000,
            gone,
            |_| {
                asked += 1;
                true
            },
            false,
        );
        assert_eq!((paired, asked), (Some(info(2)), 1));
        assert_eq!(p.offer(3, Some(info(3)), 9_000, 1_000, |_| true, |_| true, false), None, "while 2 lives");
        assert_eq!((p.judge(2), p.repairs()), (Verdict::Paired, 1));
    }
}
