//! Fast depth of field: a gather of each pixel's circle of confusion.
//!
//! Each sample `q` of the sharp image spreads its value uniformly over a
//! disc of radius `r_q` (half its CoC, at least half a pixel), with an
//! anti-aliased rim so the kernel changes continuously with depth. A pixel
//! `p` collects the samples whose disc covers it, in two groups:
//!
//! * samples clearly in front of `p` (`z_q < 0.9·z_p`) keep their own
//!   radius: a blurred near trunk spreads over what lies behind it; their
//!   summed weight is the fraction `α` of `p`'s view they block;
//! * the rest may spread over `p` by at most `p`'s own radius, so a sharp
//!   trunk is not smeared by the blurred background behind it.
//!
//! `p = α·front + (1 − α)·back`, each group normalised by its weight. This
//! per-tap test is costly, so it runs only in tiles near a depth edge; a
//! tile whose neighbourhood radii agree within a tolerance uses a
//! constant-radius disc summed row by row from prefix sums (O(r) instead of
//! O(r²) per pixel).

use blurnav_core::Image;
use rayon::prelude::*;

const TILE: usize = 16;
const FRONT_RATIO: f32 = 0.9;

/// Scratch reused from frame to frame.
#[derive(Debug, Default)]
pub(crate) struct DofScratch {
    prefix: Vec<f64>,
    inv_area: Vec<f32>,
    tile_rmax: Vec<f32>,
    tile_rmin: Vec<f32>,
    /// Per tile: window radius of the gather, and whether it is smooth.
    tile_plan: Vec<(f32, bool)>,
}

/// Blur `sharp` (with z-depth `depth` and CoC radii `radius`, already
/// clamped to ≥ 0.5 px) into `out`.
pub(crate) fn gather(
    sharp: &Image<f32>,
    depth: &Image<f32>,
    radius: &Image<f32>,
    tolerance_px: f32,
    s: &mut DofScratch,
    out: &mut Image<f32>,
) {
    let (w, h) = (sharp.width, sharp.height);
    out.reset(w, h, 0.0);
    if w == 0 || h == 0 {
        return;
    }
    let global_max = radius.data.iter().copied().fold(0.5f32, f32::max);
    if global_max <= 0.5 {
        // Every disc is the pixel itself: the pinhole image.
        out.data.copy_from_slice(&sharp.data);
        return;
    }
    // Row prefix sums (f64: differences of long sums must stay exact).
    s.prefix.clear();
    s.prefix.resize(h * (w + 1), 0.0);
    s.prefix
        .par_chunks_mut(w + 1)
        .zip(sharp.data.par_chunks(w))
        .for_each(|(p, row)| {
            let mut acc = 0.0f64;
            p[0] = 0.0;
            for (i, &v) in row.iter().enumerate() {
                acc += v as f64;
                p[i + 1] = acc;
            }
        });
    s.inv_area.clear();
    s.inv_area.extend(
        radius
            .data
            .iter()
            .map(|&r| 1.0 / (std::f32::consts::PI * r * r).max(1.0)),
    );
    // Tile statistics and plans.
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    s.tile_rmax.clear();
    s.tile_rmin.clear();
    s.tile_rmax.resize(tx * ty, 0.5);
    s.tile_rmin.resize(tx * ty, f32::MAX);
    for y in 0..h {
        let row = radius.row(y);
        for (i, chunk) in row.chunks(TILE).enumerate() {
            let k = (y / TILE) * tx + i;
            let (lo, hi) = chunk
                .iter()
                .fold((f32::MAX, 0.5f32), |(lo, hi), &r| (lo.min(r), hi.max(r)));
            s.tile_rmax[k] = s.tile_rmax[k].max(hi);
            s.tile_rmin[k] = s.tile_rmin[k].min(lo);
        }
    }
    let reach_tiles = ((global_max + 1.0) / TILE as f32).ceil() as isize;
    s.tile_plan.clear();
    for j in 0..ty as isize {
        for i in 0..tx as isize {
            let mut rmax = s.tile_rmax[(j as usize) * tx + i as usize];
            let mut rmin = s.tile_rmin[(j as usize) * tx + i as usize];
            for dj in -reach_tiles..=reach_tiles {
                for di in -reach_tiles..=reach_tiles {
                    let (ii, jj) = (i + di, j + dj);
                    if ii < 0 || jj < 0 || ii >= tx as isize || jj >= ty as isize {
                        continue;
                    }
                    let k = jj as usize * tx + ii as usize;
                    // Pixel gap between the two tiles' rectangles.
                    let gx = ((di.abs() - 1).max(0) as usize * TILE) as f32;
                    let gy = ((dj.abs() - 1).max(0) as usize * TILE) as f32;
                    let gap = (gx * gx + gy * gy).sqrt();
                    if s.tile_rmax[k] + 1.0 >= gap {
                        rmax = rmax.max(s.tile_rmax[k]);
                        rmin = rmin.min(s.tile_rmin[k]);
                    }
                }
            }
            s.tile_plan.push((rmax, rmax - rmin <= tolerance_px));
        }
    }
    let (prefix, inv_area, plan) = (&s.prefix, &s.inv_area, &s.tile_plan);
    out.data.par_chunks_mut(w).enumerate().for_each(|(y, out_row)| {
        for (x, o) in out_row.iter_mut().enumerate() {
            let (reach, smooth) = plan[(y / TILE) * tx + x / TILE];
            *o = if smooth {
                disc_prefix(sharp, prefix, radius.data[y * w + x], x, y)
            } else {
                disc_occlusion(sharp, depth, radius, inv_area, reach, x, y)
            };
        }
    });
}

/// Constant-radius disc: for each row the chord `[x + ½ − hw, x + ½ + hw]`
/// is integrated exactly (fractional end pixels) from the prefix sums.
#[inline]
fn disc_prefix(sharp: &Image<f32>, prefix: &[f64], r: f32, x: usize, y: usize) -> f32 {
    let (w, h) = (sharp.width, sharp.height);
    let r = r as f64;
    let rows = r.floor() as isize;
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    let cx = x as f64 + 0.5;
    for dy in -rows..=rows {
        let yy = y as isize + dy;
        if yy < 0 || yy >= h as isize {
            continue;
        }
        let yy = yy as usize;
        let hw = (r * r - (dy * dy) as f64).max(0.0).sqrt();
        let a = (cx - hw).max(0.0);
        let b = (cx + hw).min(w as f64);
        if b <= a {
            continue;
        }
        let p = &prefix[yy * (w + 1)..(yy + 1) * (w + 1)];
        let row = sharp.row(yy);
        let f = |s: f64| {
            let i = s.floor() as usize;
            if i >= w {
                p[w]
            } else {
                p[i] + (s - i as f64) * row[i] as f64
            }
        };
        sum += f(b) - f(a);
        weight += b - a;
    }
    if weight > 0.0 { (sum / weight) as f32 } else { sharp.data[y * w + x] }
}

/// Occlusion-aware scatter-as-gather over the window of radius `reach`.
#[inline]
fn disc_occlusion(
    sharp: &Image<f32>,
    depth: &Image<f32>,
    radius: &Image<f32>,
    inv_area: &[f32],
    reach: f32,
    x: usize,
    y: usize,
) -> f32 {
    let (w, h) = (sharp.width, sharp.height);
    let i = y * w + x;
    let (rp, zp) = (radius.data[i], depth.data[i]);
    let zlim = FRONT_RATIO * zp;
    let rw = (reach + 0.5).ceil() as isize;
    let x0 = (x as isize - rw).max(0) as usize;
    let x1 = (x as isize + rw).min(w as isize - 1) as usize;
    let (mut wf, mut cf, mut wb, mut cb) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for dy in -rw..=rw {
        let yy = y as isize + dy;
        if yy < 0 || yy >= h as isize {
            continue;
        }
        let base = yy as usize * w;
        let dy2 = (dy * dy) as f32;
        let cs = &sharp.data[base + x0..=base + x1];
        let zs = &depth.data[base + x0..=base + x1];
        let rs = &radius.data[base + x0..=base + x1];
        let ia = &inv_area[base + x0..=base + x1];
        let mut dx = x0 as f32 - x as f32;
        for (((&c, &z), &r), &a) in cs.iter().zip(zs).zip(rs).zip(ia) {
            let d = (dx * dx + dy2).sqrt();
            dx += 1.0;
            let front = z < zlim;
            let reff = if front { r } else { r.min(rp) };
            let wq = (reff - d + 0.5).clamp(0.0, 1.0) * a;
            let wfq = if front { wq } else { 0.0 };
            let wbq = wq - wfq;
            wf += wfq;
            cf += wfq * c;
            wb += wbq;
            cb += wbq * c;
        }
    }
    let back = if wb > 0.0 { cb / wb } else { sharp.data[i] };
    if wf > 0.0 {
        let alpha = wf.min(1.0);
        alpha * (cf / wf) + (1.0 - alpha) * back
    } else {
        back
    }
}
