//! The perception step allocates nothing after warm-up.
//!
//! Counting allocations needs a `GlobalAlloc` implementation, which is
//! `unsafe` by definition; this test file is the one place that needs it.
#![allow(unsafe_code)]
#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use blurnav_core::ThinLens;
use blurnav_focus::{FocusMeasure, Perception, PerceptionConfig, ThresholdRule};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards every call unchanged to the system allocator; only
// counts on the side.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

// One test in this file: the counter is process-wide, so no other test may
// run beside it.
#[test]
fn steps_allocate_nothing_after_warm_up() {
    let events = common::synthetic_recording(3, 77_777, 30, &[12]);
    let configs = [
        PerceptionConfig::default(),
        PerceptionConfig {
            threshold: ThresholdRule::Percentile { p: 90.0 },
            measure: FocusMeasure::Tenengrad {
                window_px: 16,
                stride_px: 16,
            },
            min_sharpness: 0.2,
            ..Default::default()
        },
        PerceptionConfig {
            threshold: ThresholdRule::MeanStd { k: 2.0 },
            ..Default::default()
        },
    ];
    for config in configs {
        let mut p = Perception::new(&ThinLens::default(), &config).unwrap();
        let mut out = Vec::with_capacity(64);
        let split = events.len() / 5;
        p.push(events.slice(0, split), &mut out).unwrap(); // warm-up
        let warm = out.len();
        assert!(warm >= 3);

        ALLOCATIONS.store(0, Ordering::Relaxed);
        COUNTING.store(true, Ordering::Relaxed);
        let mut start = split;
        while start < events.len() {
            let end = (start + 997).min(events.len());
            p.push(events.slice(start, end), &mut out).unwrap();
            start = end;
        }
        p.flush(&mut out);
        let (a, b) = events.time_range(78_000, 79_000);
        let direct = p.process_window(events.slice(a, b), 78_000, 79_000);
        COUNTING.store(false, Ordering::Relaxed);

        assert!(direct.is_ok());
        assert!(out.len() >= 28 && out.len() <= 64, "{}", out.len());
        let n = ALLOCATIONS.load(Ordering::Relaxed);
        assert_eq!(
            n,
            0,
            "{n} allocations in {} steps with {config:?}",
            out.len() - warm + 1
        );
    }
}
