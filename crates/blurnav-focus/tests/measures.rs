//! Focus measures against direct per-window computations.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use blurnav_core::Image;
use blurnav_focus::{
    EventFrame, FocusMeasure, SharpnessMap, SharpnessScratch, WindowGrid, local_variance_into,
    local_variance_naive, sharpness_into,
};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// A random frame: each pixel fires with probability `p`, `1..=max_count` times.
fn random_frame(seed: u64, w: usize, h: usize, p: f64, max_count: u32) -> EventFrame {
    let mut rng = Pcg64::seed_from_u64(seed);
    let mut f = EventFrame::new(w, h).unwrap();
    for y in 0..h {
        for x in 0..w {
            if rng.random::<f64>() < p {
                for _ in 0..rng.random_range(1..=max_count) {
                    f.add(x as u16, y as u16);
                }
            }
        }
    }
    f
}

#[test]
fn integral_variance_matches_naive_f64_including_borders() {
    let grids = [
        (32, 1),
        (32, 8),
        (32, 32),
        (8, 3),
        (7, 2),
        (5, 5),
        (1, 1),
        (13, 13),
    ];
    let mut scratch = SharpnessScratch::new();
    let mut out = SharpnessMap::new(WindowGrid::new(1, 1, 1, 1).unwrap());
    let mut checked = 0;
    for (seed, (w, h, p, max_count)) in [
        (70, 50, 0.03, 1),     // sparse, like a 1 ms window
        (67, 41, 0.5, 4),      // dense
        (40, 37, 0.2, 60_000), // huge counts (no cancellation allowed)
        (9, 100, 0.3, 3),      // narrower than the window
    ]
    .into_iter()
    .enumerate()
    {
        let frame = random_frame(seed as u64, w, h, p, max_count);
        for (window, stride) in grids {
            local_variance_into(&frame, window, stride, &mut scratch, &mut out).unwrap();
            let naive = local_variance_naive(frame.counts(), &out.grid);
            assert_eq!(
                (out.values.width, out.values.height),
                (naive.width, naive.height)
            );
            for (k, (&fast, &slow)) in out.values.data.iter().zip(&naive.data).enumerate() {
                let err = (f64::from(fast) - slow).abs();
                assert!(
                    err <= 1e-5 * slow.abs() + 1e-12,
                    "{w}×{h} window {window} stride {stride} sample {k}: {fast} vs {slow}"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 20_000, "{checked}");
}

#[test]
fn tiled_and_coarse_sliding_agree_with_dense_sliding() {
    let frame = random_frame(7, 96, 64, 0.1, 2);
    let mut scratch = SharpnessScratch::new();
    let grid1 = WindowGrid::new(96, 64, 32, 1).unwrap();
    let mut dense = SharpnessMap::new(grid1);
    local_variance_into(&frame, 32, 1, &mut scratch, &mut dense).unwrap();

    // Tile (i, j) covers [32i, 32i+32): the dense sample at its centre pixel.
    let mut tiled = SharpnessMap::new(grid1);
    let tiles = FocusMeasure::TiledVariance { tile_px: 32 };
    sharpness_into(&frame, &tiles, &mut scratch, &mut tiled).unwrap();
    assert_eq!((tiled.values.width, tiled.values.height), (3, 2));
    for j in 0..2 {
        for i in 0..3 {
            let d = *dense.values.at(32 * i + 16, 32 * j + 16);
            assert_eq!(*tiled.values.at(i, j), d, "tile ({i}, {j})");
        }
    }
    // Stride 8 samples the same sliding window at (8i+4, 8j+4), borders included.
    let mut coarse = SharpnessMap::new(grid1);
    local_variance_into(&frame, 32, 8, &mut scratch, &mut coarse).unwrap();
    for j in 0..coarse.grid.rows {
        for i in 0..coarse.grid.cols {
            let d = *dense.values.at(8 * i + 4, 8 * j + 4);
            assert_eq!(*coarse.values.at(i, j), d, "sample ({i}, {j})");
        }
    }
    // The picture helper expands to sensor resolution.
    let mut full = Image::new(1, 1, 0.0f32);
    coarse.to_full_resolution_into(&mut full);
    assert_eq!((full.width, full.height), (96, 64));
    assert_eq!(*full.at(13, 9), *coarse.values.at(1, 1));
}

/// Direct per-pixel energies for the gradient measures (borders replicated).
fn naive_energy(counts: &Image<u16>, grid: &WindowGrid, tenengrad: bool) -> Image<f64> {
    let (w, h) = (counts.width as isize, counts.height as isize);
    let e = |x: isize, y: isize| {
        f64::from(*counts.at(x.clamp(0, w - 1) as usize, y.clamp(0, h - 1) as usize))
    };
    let energy = |x: isize, y: isize| {
        if tenengrad {
            let gx = e(x + 1, y - 1) + 2.0 * e(x + 1, y) + e(x + 1, y + 1)
                - e(x - 1, y - 1)
                - 2.0 * e(x - 1, y)
                - e(x - 1, y + 1);
            let gy = e(x - 1, y + 1) + 2.0 * e(x, y + 1) + e(x + 1, y + 1)
                - e(x - 1, y - 1)
                - 2.0 * e(x, y - 1)
                - e(x + 1, y - 1);
            gx * gx + gy * gy
        } else {
            let l = 4.0 * e(x, y) - e(x - 1, y) - e(x + 1, y) - e(x, y - 1) - e(x, y + 1);
            l * l
        }
    };
    let mut out = Image::new(grid.cols, grid.rows, 0.0);
    for j in 0..grid.rows {
        let (y0, y1) = grid.window_y_px(j);
        for i in 0..grid.cols {
            let (x0, x1) = grid.window_x_px(i);
            let mut s = 0.0;
            for y in y0..y1 {
                for x in x0..x1 {
                    s += energy(x as isize, y as isize);
                }
            }
            *out.at_mut(i, j) = s / ((x1 - x0) * (y1 - y0)) as f64;
        }
    }
    out
}

#[test]
fn rate_laplacian_and_tenengrad_match_direct_sums() {
    let frame = random_frame(11, 53, 38, 0.08, 3);
    let mut scratch = SharpnessScratch::new();
    let mut out = SharpnessMap::new(WindowGrid::new(1, 1, 1, 1).unwrap());
    for (window, stride) in [(16, 4), (9, 9), (6, 1)] {
        let grid = WindowGrid::new(53, 38, window, stride).unwrap();
        let rate = FocusMeasure::EventRate {
            window_px: window as u32,
            stride_px: stride as u32,
        };
        sharpness_into(&frame, &rate, &mut scratch, &mut out).unwrap();
        for j in 0..grid.rows {
            let (y0, y1) = grid.window_y_px(j);
            for i in 0..grid.cols {
                let (x0, x1) = grid.window_x_px(i);
                let s: f64 = (y0..y1)
                    .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                    .map(|(x, y)| f64::from(*frame.counts().at(x, y)))
                    .sum();
                let want = s / ((x1 - x0) * (y1 - y0)) as f64;
                assert!((f64::from(*out.values.at(i, j)) - want).abs() <= 1e-6 * want + 1e-12);
            }
        }
        for tenengrad in [false, true] {
            let m = if tenengrad {
                FocusMeasure::Tenengrad {
                    window_px: window as u32,
                    stride_px: stride as u32,
                }
            } else {
                FocusMeasure::LaplacianEnergy {
                    window_px: window as u32,
                    stride_px: stride as u32,
                }
            };
            sharpness_into(&frame, &m, &mut scratch, &mut out).unwrap();
            let want = naive_energy(frame.counts(), &grid, tenengrad);
            for (k, (&a, &b)) in out.values.data.iter().zip(&want.data).enumerate() {
                assert!(
                    (f64::from(a) - b).abs() <= 1e-5 * b + 1e-9,
                    "{m:?} sample {k}: {a} vs {b}"
                );
            }
        }
    }
}

#[test]
fn sharp_band_has_higher_variance_than_sparse_background() {
    // The physics the method rests on: dense firing (a sharp near edge)
    // gives a high local variance; sparse firing (blurred far) a low one.
    let mut f = EventFrame::new(128, 64).unwrap();
    let mut rng = Pcg64::seed_from_u64(3);
    for y in 0..64u16 {
        for x in 0..128u16 {
            let p = if (40..60).contains(&x) { 0.3 } else { 0.003 };
            if rng.random::<f64>() < p {
                f.add(x, y);
            }
        }
    }
    let mut out = SharpnessMap::new(WindowGrid::new(1, 1, 1, 1).unwrap());
    local_variance_into(&f, 32, 8, &mut SharpnessScratch::new(), &mut out).unwrap();
    let band = out.value_at_px(50, 32).unwrap();
    let background = out.value_at_px(110, 32).unwrap();
    assert!(band > 0.1 && background < 0.01, "{band} vs {background}");
    assert!(out.value_at_px(128, 0).is_none());
    // An invalid (unvalidated) measure is an error, not a panic.
    let bad = FocusMeasure::LocalVariance {
        window_px: 4,
        stride_px: 8,
    };
    assert!(sharpness_into(&f, &bad, &mut SharpnessScratch::new(), &mut out).is_err());
}
