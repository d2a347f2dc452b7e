//! A counting global allocator: a test binary that installs [`Counting`]
//! sees, through [`counted`], how often a piece of code allocates on its
//! thread.
//!
//! ```
//! use quadcart_test_support::heap::{Counting, counted, installed};
//!
//! #[global_allocator]
//! static GLOBAL: Counting = Counting;
//!
//! assert!(installed());
//! let v = vec![1.0_f64; 100];
//! let (sum, n) = counted(|| v.iter().sum::<f64>());
//! assert_eq!((sum, n), (100.0, 0));
//! ```

// A global allocator is an `unsafe impl` by definition; this one only
// forwards to the system allocator and counts.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting allocations per thread. Install it with
/// `#[global_allocator] static GLOBAL: Counting = Counting;` in the test
/// binary; without it [`counted`] always reports zero.
#[derive(Debug, Clone, Copy, Default)]
pub struct Counting;

thread_local! {
    /// Allocations counted on this thread (tests run on several threads, and
    /// the harness allocates on its own).
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn note() {
    // `try_with`: the thread-local may already be gone while a thread exits.
    let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
}

// SAFETY: forwards every call unchanged to `System`, which upholds the
// `GlobalAlloc` contract; counting touches only a const thread-local `Cell`,
// which does not allocate.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note();
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Runs `f` and returns its result with the number of allocations (fresh,
/// zeroed or resized) it made on this thread.
pub fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = ALLOCATIONS.with(Cell::get);
    let r = f();
    (r, ALLOCATIONS.with(Cell::get) - before)
}

/// Whether [`Counting`] is this binary's global allocator: [`counted`] sees
/// a fresh allocation.
#[must_use]
pub fn installed() -> bool {
    let (v, n) = counted(|| std::hint::black_box(vec![1.0_f64; 100]));
    v.len() == 100 && n >= 1
}
