//! Whom a process obeys: the plant one controller, the controller one
//! plant. Each pins its peer's publisher — by the iceoryx2 publisher id
//! every sample carries as its origin — and a sample from any other is an
//! intruder's: counted, never acted on. The plant's watchdog then holds the
//! drives safe until its controller answers again; the controller answers
//! no intruder's state. A pure rule: the process asks the services who is
//! there and whose child a process is, and hands the answers in.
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

use balbot_wire::ports::PublisherInfo;

/// Who may pair with the plant.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PairRule {
    /// Only a process with the plant's own parent (the launcher's children).
    Siblings,
    /// The first controller; later ones on the operator's word.
    #[default]
    Operator,
}

/// What the process knows of a newcomer when it asks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Newcomer {
    pub publisher: PublisherInfo,
    /// Its process has the plant's parent.
    pub sibling: bool,
}

impl Newcomer {
    /// `publisher` as the rule sees it from a process whose parent is
    /// `parent_pid` (reads `/proc` without allocating).
    pub fn of(publisher: PublisherInfo, parent_pid: i32) -> Self {
        let sibling = publisher.pid.and_then(crate::process_tree::parent_of).is_some_and(|ppid| ppid == parent_pid);
        Newcomer { publisher, sibling }
    }
}

/// The rule's verdict on a sample's publisher.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The paired controller's: to the tick core.
    Paired,
    /// Someone else's: counted, never applied.
    Intruder,
}

/// The pairing and its rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pairing {
    rule: PairRule,
    pinned: Option<PublisherInfo>,
    /// Pairings after the first.
    repairs: u64,
}

impl Pairing {
    pub fn new(rule: PairRule) -> Self {
        Self { rule, pinned: None, repairs: 0 }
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

    /// Offer `newcomer` the pairing: taken when nobody is paired yet or
    /// the pinned one is gone (`pinned_present` false), and the rule lets
    /// it (`operator_consents`: the operator re-armed). Returns whether it paired.
    pub fn offer(&mut self, newcomer: Newcomer, pinned_present: bool, operator_consents: bool) -> bool {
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

/// The pairing as a process drives it, plant and controller alike: the
/// rule's state, this process's parent (whose children are siblings), and
/// when a newcomer was last considered.
#[derive(Debug, Clone, Copy)]
pub struct Peer {
    pairing: Pairing,
    parent_pid: i32,
    last_offer_ns: Option<u64>,
}

impl Peer {
    pub fn new(rule: PairRule) -> Self {
        // SAFETY: getppid cannot fail.
        let parent_pid = unsafe { libc::getppid() };
        Self { pairing: Pairing::new(rule), parent_pid, last_offer_ns: None }
    }

    pub fn judge(&self, id: u128) -> Verdict {
        self.pairing.judge(id)
    }

    pub fn pinned(&self) -> Option<PublisherInfo> {
        self.pairing.pinned()
    }

    pub fn repairs(&self) -> u64 {
        self.pairing.repairs()
    }

    /// The peer connects: pair with `listed`, the service's publisher, if the rule lets it.
    pub fn connect(&mut self, listed: PublisherInfo) -> bool {
        self.pairing.offer(Newcomer::of(listed, self.parent_pid), false, false)
    }

    /// A sample from `origin`, which [`Self::judge`] called an intruder's:
    /// pair with it when it is `listed` (the service's publisher now), the
    /// pinned one is gone (`pinned_present` says) and the rule lets it
    /// (`consent`: the operator's word). Considered at most once per
    /// `interval_ns`, so a flood costs a compare per sample, and the
    /// sibling check (a `/proc` read) only when it can matter. Returns the
    /// newly paired publisher.
    pub fn offer(
        &mut self,
        origin: u128,
        listed: Option<PublisherInfo>,
        now_ns: u64,
        interval_ns: u64,
        pinned_present: impl FnOnce(u128) -> bool,
        consent: bool,
    ) -> Option<PublisherInfo> {
        if self.last_offer_ns.is_some_and(|t| now_ns.saturating_sub(t) < interval_ns) {
            return None;
        }
        self.last_offer_ns = Some(now_ns);
        let candidate = listed.filter(|p| p.id == origin)?;
        if self.pairing.pinned().is_some_and(|p| pinned_present(p.id)) {
            return None;
        }
        self.pairing.offer(Newcomer::of(candidate, self.parent_pid), false, consent).then_some(candidate)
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
        assert!(!p.offer(newcomer(9, false), false, true), "a stranger first is refused");
        assert_eq!(p.judge(9), Verdict::Intruder);
        assert!(p.offer(newcomer(1, true), false, false));
        assert_eq!((p.judge(1), p.judge(2)), (Verdict::Paired, Verdict::Intruder));
        assert!(!p.offer(newcomer(2, true), true, true), "not while the pinned one is there");
        assert!(!p.offer(newcomer(3, false), false, true), "a stranger never, even with consent");
        assert!(p.offer(newcomer(4, true), false, false), "the launcher's restart pairs");
        assert_eq!((p.judge(1), p.judge(4), p.repairs()), (Verdict::Intruder, Verdict::Paired, 1));
    }

    #[test]
    fn a_standalone_plant_repairs_only_on_the_operators_word() {
        let mut p = Pairing::new(PairRule::Operator);
        assert!(p.offer(newcomer(1, false), false, false), "the first controller pairs");
        assert!(!p.offer(newcomer(2, false), false, false), "gone, but nobody vouched for the next");
        assert_eq!(p.judge(2), Verdict::Intruder);
        assert!(p.offer(newcomer(2, false), false, true), "the operator re-armed");
        assert_eq!(p.judge(2), Verdict::Paired);
    }
}
