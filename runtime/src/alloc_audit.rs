//! Marks the one place a balbot loop knowingly allocates: inside iceoryx2
//! 0.10's `Publisher::loan_uninit`, which boxes a 48-byte reference-counted
//! chunk handle per loan (`ChunkMutSharedState::new`) and frees it on
//! `send`. The no-allocation test tells those apart from balbot's own
//! allocations, which must be none; glibc serves the pattern (one block
//! allocated and freed per sample) from its per-thread cache, lock-free.
//!
//! The marker is a thread-local counter: a few instructions, no allocation.

use std::cell::Cell;

thread_local! {
    static DEPTH: Cell<u32> = const { Cell::new(0) };
}

/// Run `f` (an iceoryx2 call) marked as upstream code.
#[inline]
pub fn upstream<R>(f: impl FnOnce() -> R) -> R {
    DEPTH.with(|d| d.set(d.get() + 1));
    let r = f();
    DEPTH.with(|d| d.set(d.get() - 1));
    r
}

/// The calling thread is inside [`upstream`] (for counting allocators).
#[inline]
pub fn in_upstream() -> bool {
    DEPTH.try_with(|d| d.get() > 0).unwrap_or(false)
}
