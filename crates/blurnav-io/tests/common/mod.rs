//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use blurnav_core::{Event, EventBuffer};
use blurnav_io::{ALL_FORMATS, Format};

/// `../shared/data` relative to the workspace, or `None` (with the reason
/// printed) when this checkout has no shared data.
pub fn shared_data() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if dir.join("expected.json").is_file() {
        Some(dir)
    } else {
        eprintln!(
            "skipping: {} is absent (a fresh clone has no ../shared)",
            dir.display()
        );
        None
    }
}

/// A small counter-hash (SplitMix64) so the tests need no RNG crate.
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// `n` time-sorted events on a `w`×`h` sensor from `seed`, with runs of
/// same-time neighbours (as real sensors produce) and gaps long enough to
/// wrap EVT 3.0's 24-bit time counter.
pub fn synthetic(n: usize, w: u16, h: u16, seed: u64) -> EventBuffer {
    let mut t = 1_000i64;
    let mut out = EventBuffer::with_capacity(n);
    let mut i = 0;
    while out.len() < n {
        let r = mix(seed ^ (i as u64));
        i += 1;
        t += match r % 100 {
            0 => 20_000_000, // > 16.7 s: an EVT 3.0 wrap
            1..=30 => 0,
            _ => (r >> 8) as i64 % 300,
        };
        let x = ((r >> 20) % u64::from(w)) as u16;
        let y = ((r >> 36) % u64::from(h)) as u16;
        let on = (r >> 50) & 1 == 1;
        let run = 1 + (r >> 52) as usize % 5;
        for k in 0..run {
            if out.len() == n {
                break;
            }
            let xk = x.saturating_add(k as u16 * 2).min(w - 1);
            out.push(Event {
                t_us: t,
                x: xk,
                y,
                on,
            });
        }
    }
    out
}

/// The saved fuzz inputs, `tests/regressions/*` (its README excepted), in
/// name order.
pub fn saved_fuzz_inputs() -> Vec<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/regressions");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("tests/regressions exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_none_or(|e| e != "md"))
        .collect();
    files.sort();
    files
}

/// Every format this build reads (HDF5 only with its feature).
pub fn readable_formats() -> impl Iterator<Item = Format> {
    ALL_FORMATS
        .into_iter()
        .filter(|&f| f != Format::Hdf5 || cfg!(feature = "hdf5"))
}
