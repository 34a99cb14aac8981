//! # cdpr-testing
//!
//! A counting global allocator shared by the `*_alloc` test binaries: each installs it with
//! `#[global_allocator] static GLOBAL: cdpr_testing::Counting = cdpr_testing::Counting;` and compares
//! [`allocs`] before and after the code under test.
//!
//! The count is per thread, so the test harness's own threads cannot disturb it.
//!
//! With the `iceoryx` feature, [`isolated_config`]: an iceoryx2 config with a private
//! prefix, so cross-process tests run in parallel on one host.

#[cfg(feature = "iceoryx")]
mod iceoryx;
#[cfg(feature = "iceoryx")]
pub use iceoryx::{isolated_config, IsolatedConfig};

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

pub struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        let _ = ALLOCS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

/// Allocations (and reallocations) made by this thread so far.
pub fn allocs() -> usize {
    ALLOCS.with(|c| c.get())
}
