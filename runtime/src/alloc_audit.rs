//! Marks the one place a balbot loop knowingly allocates: inside iceoryx2
//! 0.10's `Publisher::loan_uninit`, which boxes a 48-byte reference-counted
//! chunk handle per loan (`ChunkMutSharedState::new`) and frees it on
//! `send`. The no-allocation test tells those apart from balbot's own
//! allocations, which must be none; glibc serves the pattern (one block
//! allocated and freed per sample) from its per-thread cache, lock-free.
//!
//! A test double: only with the `alloc-audit` feature, which the
//! no-allocation tests turn on (a dev-dependency), is the marker a
//! thread-local counter and [`Counting`] there — the allocator those tests
//! install, counting a thread's own allocations and those inside
//! [`upstream`] apart (a test may mark its stand-in hardware's work so
//! too). A robot's build has neither: [`upstream`] is the call itself.

#[cfg(feature = "alloc-audit")]
use std::cell::Cell;

#[cfg(feature = "alloc-audit")]
thread_local! {
    static DEPTH: Cell<u32> = const { Cell::new(0) };
}

/// Run `f` (an iceoryx2 call) marked as upstream code.
#[inline]
pub fn upstream<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(feature = "alloc-audit")]
    DEPTH.with(|d| d.set(d.get() + 1));
    let r = f();
    #[cfg(feature = "alloc-audit")]
    DEPTH.with(|d| d.set(d.get() - 1));
    r
}

/// The calling thread is inside [`upstream`] (for counting allocators).
#[inline]
#[cfg(feature = "alloc-audit")]
pub fn in_upstream() -> bool {
    DEPTH.try_with(|d| d.get() > 0).unwrap_or(false)
}

#[cfg(feature = "alloc-audit")]
thread_local! {
    static AUDITED: Cell<bool> = const { Cell::new(false) };
    static OWN: Cell<u64> = const { Cell::new(0) };
    static UPSTREAM: Cell<u64> = const { Cell::new(0) };
}

/// A counting global allocator for the no-allocation tests
/// (`#[global_allocator] static A: Counting = Counting;`): on a thread that
/// switched [`audit`] on, it counts every allocation, those inside
/// [`upstream`] apart. Everything is passed on to the system allocator.
#[cfg(feature = "alloc-audit")]
pub struct Counting;

#[cfg(feature = "alloc-audit")]
fn count() {
    // try_with: the allocator also runs while thread-locals are torn down.
    if AUDITED.try_with(Cell::get).unwrap_or(false) {
        let counter = if in_upstream() { &UPSTREAM } else { &OWN };
        let _ = counter.try_with(|c| c.set(c.get() + 1));
    }
}

#[cfg(feature = "alloc-audit")]
// SAFETY: every call is passed on unchanged to the system allocator, which
// upholds GlobalAlloc's contract; counting touches only thread-locals.
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        count();
        // SAFETY: the caller's layout, as GlobalAlloc::alloc requires.
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        // SAFETY: ptr came from System.alloc/realloc with this layout.
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        count();
        // SAFETY: ptr came from System with this layout; new_size as the caller gives it.
        unsafe { std::alloc::System.realloc(ptr, layout, new_size) }
    }
}

/// Count (or stop counting) this thread's allocations under [`Counting`];
/// returns this thread's counts so far: (own, upstream).
#[cfg(feature = "alloc-audit")]
pub fn audit(on: bool) -> (u64, u64) {
    AUDITED.with(|a| a.set(on));
    (OWN.with(Cell::get), UPSTREAM.with(Cell::get))
}
