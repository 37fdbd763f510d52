//! After the first frame, `Detector::detect` allocates only its result (the `Detection`'s
//! cluster and edge lists): every working buffer is reused. Checked with a counting allocator.
#![allow(unsafe_code)] // a GlobalAlloc wrapper needs `unsafe impl`; test-only.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

mod common;

use exograsp_core::{DepthImage, DetectConfig, Detector, NoClock};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);
static BYTES: AtomicUsize = AtomicUsize::new(0);

// SAFETY: every method forwards its arguments unchanged to the system allocator, which upholds
// GlobalAlloc's contract; the counters are atomics and allocate nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(layout.size(), Ordering::Relaxed);
        // SAFETY: the caller's `layout` obligations (non-zero size) are passed on as they came.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from this allocator, i.e. from `System`, with this `layout`.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::Relaxed);
        BYTES.fetch_add(new_size, Ordering::Relaxed);
        // SAFETY: `ptr` came from `System` with `layout`; the caller's `new_size` obligations
        // are passed on as they came.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn load(name: &str) -> DepthImage {
    common::load_fixture(&format!("uois_lab_tabletop/{name}"))
}

#[test]
fn steady_state_allocates_only_the_result() {
    let frames: Vec<DepthImage> = (0..9)
        .map(|i| load(&format!("image_000{i}_depth.png")))
        .collect();
    let intr = common::uois_intrinsics();
    let mut det = Detector::new(DetectConfig::default()).unwrap();
    // Warm up on every frame so each buffer has reached its largest size.
    for f in &frames {
        det.detect(f, &intr, &mut NoClock).unwrap();
    }
    for f in &frames {
        let (a0, b0) = (
            ALLOCS.load(Ordering::Relaxed),
            BYTES.load(Ordering::Relaxed),
        );
        let d = det.detect(f, &intr, &mut NoClock).unwrap();
        let (a1, b1) = (
            ALLOCS.load(Ordering::Relaxed),
            BYTES.load(Ordering::Relaxed),
        );
        // The result: two growing Vecs (clusters, edges). Geometric growth allocates at most
        // 2 × the final capacity in total, and the capacity is at most 2 × the length.
        let result_bytes = 4
            * (d.clusters.len() * std::mem::size_of::<exograsp_core::Cluster>()
                + d.edges.len() * std::mem::size_of::<exograsp_core::Edge>())
            + 1024;
        assert!(
            a1 - a0 <= 24,
            "{} allocations in a steady-state frame",
            a1 - a0
        );
        assert!(
            b1 - b0 <= result_bytes,
            "{} bytes allocated, result needs ~{result_bytes}",
            b1 - b0
        );
    }
}
