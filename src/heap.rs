//! A counting wrapper for the global allocator: the bytes the program holds live, as opposed to
//! the resident set size, which also counts what the allocator keeps for reuse. The node
//! reports it in `/diagnostics` (`heap_live_mb`) so that a soak can tell a leak (the live
//! heap grows) from allocator retention (RSS grows, the live heap does not).

use std::alloc::{GlobalAlloc, Layout};
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering};

static LIVE: AtomicIsize = AtomicIsize::new(0);
static INSTALLED: AtomicBool = AtomicBool::new(false);

fn counted(p: *mut u8, l: Layout) -> *mut u8 {
    if !p.is_null() {
        LIVE.fetch_add(l.size() as isize, Ordering::Relaxed);
        INSTALLED.store(true, Ordering::Relaxed);
    }
    p
}

/// `#[global_allocator] static A: Counting<mimalloc::MiMalloc> = Counting(mimalloc::MiMalloc);`
pub struct Counting<A>(pub A);

unsafe impl<A: GlobalAlloc> GlobalAlloc for Counting<A> {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        // SAFETY: forwarded with the caller's layout
        counted(unsafe { self.0.alloc(l) }, l)
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        // SAFETY: as alloc
        counted(unsafe { self.0.alloc_zeroed(l) }, l)
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        // SAFETY: p was allocated by self.0 with layout l
        unsafe { self.0.dealloc(p, l) };
        LIVE.fetch_sub(l.size() as isize, Ordering::Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: forwarded; on failure the old block stays allocated
        let q = unsafe { self.0.realloc(p, l, new_size) };
        if !q.is_null() {
            LIVE.fetch_add(new_size as isize - l.size() as isize, Ordering::Relaxed);
        }
        q
    }
}

/// Bytes allocated and not yet freed through [`Counting`], or `None` when it is not the global
/// allocator.
pub fn live_bytes() -> Option<usize> {
    INSTALLED
        .load(Ordering::Relaxed)
        .then(|| LIVE.load(Ordering::Relaxed).max(0) as usize)
}

/// mimalloc v3's `mi_option_purge_delay` (its place in `mi_option_e`, include/mimalloc.h; the
/// Rust bindings name no constant for it; the test below checks it by its default, 1000 ms).
const MI_OPTION_PURGE_DELAY: libmimalloc_sys::mi_option_t = 15;

/// Makes mimalloc return memory freed back to its arena to the OS at once, instead of 1 s later
/// and only when a later page free happens to trigger the purge. After a 10 kHz pose burst the
/// node otherwise kept 2.5 MB more resident while its live heap was back to its level (soak,
/// README "Soak and faults"); no cost was measured in `slosh bench` at dx 0.04 and 0.02. The
/// environment (`MIMALLOC_PURGE_DELAY`, or its old name `MIMALLOC_RESET_DELAY`) still decides
/// where it is set. (mimalloc has read its options before `main`, so `mi_option_set_default`
/// would come too late.)
///
/// # Safety
/// `mi_option_set` is not thread safe: call this at the start of `main`, before any other
/// thread exists.
pub unsafe fn purge_promptly() {
    if !purge_delay_set_by_env() {
        // SAFETY: the caller guarantees no other thread exists
        unsafe { libmimalloc_sys::mi_option_set(MI_OPTION_PURGE_DELAY, 0) };
    }
}

/// Whether the environment sets mimalloc's purge delay (its current or its old name).
fn purge_delay_set_by_env() -> bool {
    ["MIMALLOC_PURGE_DELAY", "MIMALLOC_RESET_DELAY"]
        .iter()
        .any(|k| std::env::var_os(k).is_some())
}

/// mimalloc's purge delay now, ms.
pub fn purge_delay_ms() -> i64 {
    // SAFETY: reads an option
    unsafe { libmimalloc_sys::mi_option_get(MI_OPTION_PURGE_DELAY) as i64 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::alloc::System;

    #[test]
    fn live_bytes_follow_alloc_realloc_and_free() {
        let a = Counting(System);
        let before = LIVE.load(Ordering::Relaxed);
        unsafe {
            let l = Layout::from_size_align(1000, 8).unwrap();
            let p = a.alloc(l);
            assert_eq!(LIVE.load(Ordering::Relaxed) - before, 1000);
            let q = a.realloc(p, l, 5000);
            assert_eq!(LIVE.load(Ordering::Relaxed) - before, 5000);
            a.dealloc(q, Layout::from_size_align(5000, 8).unwrap());
        }
        assert_eq!(LIVE.load(Ordering::Relaxed), before);
        assert!(live_bytes().is_some());
    }

    #[test]
    fn the_option_index_is_the_purge_delay() {
        if purge_delay_set_by_env() {
            return; // set by the environment: nothing to tell the index by
        }
        // 1000 ms is purge_delay's default in mimalloc v3; its neighbours in the enum default
        // to 1 (deprecated_eager_commit_delay) and 0 (use_numa_nodes)
        assert_eq!(purge_delay_ms(), 1000);
        // SAFETY: other test threads run, but none uses mimalloc (not the test binary's
        // allocator) or reads its options
        unsafe { purge_promptly() };
        assert_eq!(purge_delay_ms(), 0);
    }
}
