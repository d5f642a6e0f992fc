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
}
