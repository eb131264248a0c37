//! The pairing rule ([`balbot_core::pairing`]) as a process drives it,
//! plant and controller alike: the rule's state and this process's parent,
//! whose children are siblings. The rule is the core's; the `/proc` reads
//! and `getppid` are here.

use balbot_core::pairing::{Newcomer, PairRule, Pairing, Verdict};
use balbot_wire::PublisherInfo;

#[derive(Debug, Clone, Copy)]
pub struct Peer {
    pairing: Pairing,
    parent_pid: i32,
}

impl Peer {
    pub fn new(rule: PairRule) -> Self {
        // SAFETY: getppid cannot fail.
        let parent_pid = unsafe { libc::getppid() };
        Self { pairing: Pairing::new(rule), parent_pid }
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
        self.pairing.connect(Newcomer { publisher: listed, sibling: sibling_of(listed, self.parent_pid) })
    }

    /// See [`Pairing::offer`]; the sibling check reads `/proc` without allocating.
    pub fn offer(
        &mut self,
        origin: u128,
        listed: Option<PublisherInfo>,
        now_ns: u64,
        interval_ns: u64,
        pinned_present: impl FnOnce(u128) -> bool,
        consent: bool,
    ) -> Option<PublisherInfo> {
        let parent_pid = self.parent_pid;
        let sibling = |p: PublisherInfo| sibling_of(p, parent_pid);
        self.pairing.offer(origin, listed, now_ns, interval_ns, pinned_present, sibling, consent)
    }
}

/// `p`'s process has `parent_pid` for its parent.
fn sibling_of(p: PublisherInfo, parent_pid: i32) -> bool {
    p.pid.and_then(crate::process_tree::parent_of).is_some_and(|ppid| ppid == parent_pid)
}
