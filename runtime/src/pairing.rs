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
