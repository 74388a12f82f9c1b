//! The steady-state ray path allocates nothing per packet: after a worker's pools have grown
//! to the render's deepest ray tree, the rays, hits, buckets, lanes and packets of every
//! further packet reuse them. Counted with a counting global allocator over renders of the
//! path-traced Cornell box that differ only in their samples per pixel: eight times the
//! samples (and packets) must not mean more allocations.

mod common;

use common::*;
use poxel_optimizer::Level;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering};

/// The system allocator, counting allocations (and reallocations) while `COUNTING` is set.
struct Counting;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

// Safety: every call is passed on to the system allocator unchanged; the counter is atomic.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // Safety: the caller's contract is System's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // Safety: `ptr` came from `System.alloc` with `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // Safety: the caller's contract is System's.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // Safety: `ptr` came from `System` with `layout`; the caller's contract is System's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn more_samples_do_not_mean_more_allocations() {
    let renderer = prepare(example("cornell_box.toml"), Level::O2);
    let allocations = |spp: u32| {
        let mut opts = small((32, 32), spp);
        opts.threads = Some(1);
        let before = ALLOCATIONS.load(Ordering::Relaxed);
        let (film, stats) = renderer.render(&opts).unwrap();
        let count = ALLOCATIONS.load(Ordering::Relaxed) - before;
        assert!(film.pixels.iter().flatten().any(|&x| x > 0.0));
        (count, stats.shading_samples)
    };
    let (few, few_samples) = allocations(16);
    let (many, many_samples) = allocations(128);
    assert!(
        many_samples > 6 * few_samples,
        "{few_samples} / {many_samples}"
    );
    eprintln!("{few} allocations for {few_samples} shaded samples, {many} for {many_samples}");
    // The same tiles, rows and pools; the extra packets allocate nothing. (Some slack: a
    // pool grows when a deeper or wider ray tree first appears, which more samples find —
    // measured 607 and 672 allocations, and 682 at 256 spp; one per packet would be
    // hundreds of thousands.)
    assert!(
        many <= few + few / 4,
        "{few} allocations for {few_samples} shaded samples, {many} for {many_samples}"
    );
}
