//! The bytes each thread holds from the allocator: the exact size of what a
//! computation keeps (a factorization: its factors, not its scratch), which
//! the process's memory growth measures only roughly (the allocator reuses
//! freed memory, and two threads factoring at once see each other's).
//!
//! Counting needs the binary to install [`CountingAllocator`] as its global
//! allocator (`solve` and `assemble` do); without it [`thread_net`] is
//! `None` and callers fall back to the growth of the resident set.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering};

thread_local! {
    static NET: Cell<isize> = const { Cell::new(0) };
}

static ACTIVE: AtomicBool = AtomicBool::new(false);

/// Bytes allocated minus bytes freed by the whole process.
static LIVE: AtomicIsize = AtomicIsize::new(0);

/// The system allocator, counting per thread the bytes allocated minus the
/// bytes freed.
pub struct CountingAllocator;

fn add(delta: isize) {
    LIVE.fetch_add(delta, Ordering::Relaxed);
    // during a thread's exit its counter may be gone: nothing to count then
    let _ = NET.try_with(|c| c.set(c.get() + delta));
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            add(layout.size() as isize);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            add(layout.size() as isize);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        add(-(layout.size() as isize));
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            add(new_size as isize - layout.size() as isize);
        }
        p
    }
}

impl CountingAllocator {
    /// Mark counting as live; call once at the start of `main` (the
    /// allocator cannot tell by itself whether it is the global one).
    pub fn activate(&self) {
        ACTIVE.store(true, Ordering::Relaxed);
    }
}

/// Run what allocates per-thread workspaces once in this thread (the dense
/// matrix product's packing buffers, kept for the thread's life), so that
/// they do not count as kept by the first computation measured here.
pub fn warm_thread() {
    thread_local! {
        static WARM: Cell<bool> = const { Cell::new(false) };
    }
    if WARM.with(|w| w.replace(true)) {
        return;
    }
    let a = faer::Mat::<f64>::from_fn(256, 256, |i, j| (i + j) as f64);
    let _ = &a * &a;
    let c = faer::Mat::<faer::c64>::from_fn(256, 256, |i, j| faer::c64::new(i as f64, j as f64));
    let _ = &c * &c;
}

/// Bytes allocated minus bytes freed by this thread so far, when the
/// [`CountingAllocator`] is the global allocator.
pub fn thread_net() -> Option<isize> {
    ACTIVE
        .load(Ordering::Relaxed)
        .then(|| NET.try_with(|c| c.get()).ok())
        .flatten()
}

/// Bytes the whole process holds from the allocator now (allocated minus
/// freed, on every thread), when the [`CountingAllocator`] is the global
/// allocator: what the memory ceiling of the factorization caches
/// measures against ([`crate::machine::memory_ceiling_bytes`]).
pub fn live_bytes() -> Option<usize> {
    ACTIVE
        .load(Ordering::Relaxed)
        .then(|| LIVE.load(Ordering::Relaxed).max(0) as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Counting is off unless activated by a binary that installed it.
    #[test]
    fn inactive_without_the_global_allocator() {
        if !ACTIVE.load(Ordering::Relaxed) {
            assert_eq!(thread_net(), None);
            assert_eq!(live_bytes(), None);
        }
    }
}
