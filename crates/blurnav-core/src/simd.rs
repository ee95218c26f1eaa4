//! Run a hot loop with the widest vector instructions the CPU has.
//!
//! The default x86-64 build may only assume SSE2 (4 f32 lanes). The
//! renderer's inner loops are written as plain lane-parallel arrays that
//! the compiler vectorises; compiled for AVX2 (8 lanes) each instruction
//! does twice the lanes, and the results are the same bits: Rust never fuses a
//! multiply and an add on its own, and every reduction keeps its written
//! order, so only the register width changes. [`dispatch`] checks the CPU
//! once (the standard library caches the answer) and runs the closure
//! inlined into an AVX2-enabled copy where it can, the plain copy elsewhere
//! (other CPUs, other architectures).
//!
//! The closure's body gets the wider instructions only where it is
//! inlined: call `#[inline(always)]` functions from it, and call
//! `dispatch` inside each parallel task (a rayon job boundary is a function
//! pointer, which inlining cannot cross).
//!
//! ```
//! let sum: f32 = blurnav_core::simd::dispatch(|| (0..64).map(|i| i as f32).sum());
//! assert_eq!(sum, 2016.0);
//! ```
//!
//! Tests and A/B timings can forbid the AVX2 copies process-wide with
//! [`set_wide_enabled`].

use std::sync::atomic::{AtomicBool, Ordering};

static WIDE: AtomicBool = AtomicBool::new(true);

/// Allow (the default) or forbid the AVX2 copies process-wide: for A/B
/// timing and for tests that hold the two paths to the same bits.
pub fn set_wide_enabled(enabled: bool) {
    WIDE.store(enabled, Ordering::Relaxed);
}

/// Whether [`dispatch`] runs the AVX2 copy: the CPU has AVX2 and
/// [`set_wide_enabled`] did not forbid it.
pub fn wide_active() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        WIDE.load(Ordering::Relaxed) && std::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Run `f`, compiled for AVX2 when the CPU supports it.
#[inline(always)]
pub fn dispatch<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        if wide_active() {
            // The one `unsafe` of the Rust library crates (the Python
            // bindings have one more, for `madvise`): std offers no safe
            // way to call a function compiled for a CPU feature the build
            // does not assume, and no well-kept crate wraps this idiom
            // without pulling in a SIMD framework.
            #[allow(unsafe_code)]
            // SAFETY: the only precondition of calling a
            // `#[target_feature(enable = "avx2")]` function is that the
            // CPU supports AVX2, which `wide_active` has just checked.
            return unsafe { with_avx2(f) };
        }
    }
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}
