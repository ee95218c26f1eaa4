//! Fast depth of field: a gather of each pixel's circle of confusion.
//!
//! Each sample `q` of the sharp image spreads its value uniformly over a
//! disc of radius `r_q` (half its CoC, at least half a pixel), with an
//! anti-aliased rim so the kernel changes continuously with depth. A pixel
//! `p` collects the samples whose disc covers it, in two groups:
//!
//! * samples clearly in front of `p` (`z_q < 0.7·z_p`) keep their own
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

const TILE: usize = 4;
/// A sample is in front of (behind) pixel p when its depth is below
/// (above) this ratio of p's; a curved trunk seen up close spans ~0.75.
const FRONT_RATIO: f32 = 0.7;
const LANES: usize = 8;

/// Maps a thin-lens CoC radius to the radius the discrete gather kernel
/// needs so that its horizontal variance equals the disc's (`r²/4`).
///
/// The gather works on point samples and its kernels are pixel-integrated
/// (fractional chord ends, soft rims): at radius ½ it is the identity, and
/// it grows a box-like skirt as the radius grows. Matching second moments
/// keeps small blurs (f/22's 0.7 px, or 1–2 px near the focus) right
/// instead of doubling the pixel box.
#[derive(Debug, Clone)]
pub(crate) struct RadiusMap {
    step: f64,
    table: Vec<f32>,
}

impl RadiusMap {
    pub fn new(max_radius_px: f64) -> Self {
        let step = 1.0 / 32.0;
        let n = (max_radius_px / step).ceil() as usize + 2;
        let mut table = Vec::with_capacity(n);
        for i in 0..n {
            let r = i as f64 * step;
            let target = r * r / 4.0;
            let (mut lo, mut hi) = (0.5f64, r.max(0.5) + 1.0);
            if kernel_variance(lo) >= target {
                table.push(0.5);
                continue;
            }
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                if kernel_variance(mid) < target {
                    lo = mid
                } else {
                    hi = mid
                }
            }
            table.push((0.5 * (lo + hi)) as f32);
        }
        Self { step, table }
    }

    /// Gather radius for a thin-lens CoC radius `r` (≥ ½).
    #[inline]
    pub fn map(&self, r: f64) -> f32 {
        let x = (r / self.step).max(0.0);
        let i = x as usize;
        if i + 1 >= self.table.len() {
            return self.table.last().copied().unwrap_or(0.5);
        }
        let f = (x - i as f64) as f32;
        self.table[i] + f * (self.table[i + 1] - self.table[i])
    }
}

/// Horizontal variance of the prefix-sum disc kernel of radius `r`.
fn kernel_variance(r: f64) -> f64 {
    let rows = (r + 0.5).floor() as i64;
    let (mut m0, mut m2) = (0.0, 0.0);
    for dy in -rows..=rows {
        let hw = chord(r, dy.unsigned_abs() as f64);
        let kmax = (hw + 0.5).ceil() as i64;
        for k in -kmax..=kmax {
            let kf = k as f64;
            let overlap = ((kf + 0.5).min(hw) - (kf - 0.5).max(-hw)).max(0.0);
            m0 += overlap;
            m2 += overlap * kf * kf;
        }
    }
    if m0 > 0.0 { m2 / m0 } else { 0.0 }
}

/// Gauss-averaged chord half-width of a disc of radius `r` over row band `t`.
#[inline]
fn chord(r: f64, t: f64) -> f64 {
    const G: f64 = 0.288_675_134_594_812_9; // 1/(2√3)
    let r2 = r * r;
    0.5 * ((r2 - (t - G) * (t - G)).max(0.0).sqrt() + (r2 - (t + G) * (t + G)).max(0.0).sqrt())
}

/// Chord half-widths tabulated on a 1/32-px radius grid (linear in
/// between, so still continuous in r): two square roots per row per pixel
/// were the smooth path's main cost.
#[derive(Debug, Default)]
struct ChordTable {
    /// Rows per radius entry (largest |dy| + 1).
    stride: usize,
    data: Vec<f32>,
}

impl ChordTable {
    const STEP: f32 = 1.0 / 32.0;

    fn ensure(&mut self, max_r: f32) {
        let n = (max_r / Self::STEP).ceil() as usize + 2;
        if self.stride > 0 && self.data.len() / self.stride >= n {
            return;
        }
        let stride = ((n as f32 * Self::STEP) + 0.5).floor() as usize + 1;
        self.data.clear();
        for i in 0..n {
            let r = (i as f32 * Self::STEP) as f64;
            for t in 0..stride {
                self.data.push(chord(r, t as f64) as f32);
            }
        }
        self.stride = stride;
    }

    /// `(i, frac)` locating radius `r` in the table.
    #[inline]
    fn locate(&self, r: f32) -> (usize, f32) {
        let x = r / Self::STEP;
        let i = (x as usize).min(self.data.len() / self.stride.max(1) - 2);
        (i, x - i as f32)
    }
}

/// Scratch reused from frame to frame.
#[derive(Debug, Default)]
pub(crate) struct DofScratch {
    chords: ChordTable,
    /// Per row, `w + 1` entries `[Σ row[..i], row[i]]` (0 past the end):
    /// one load gives what a fractional chord end needs.
    prefix: Vec<[f64; 2]>,
    inv_area: Vec<f32>,
    tile_rmax: Vec<f32>,
    tile_rmin: Vec<f32>,
    tile_gap: Vec<f32>,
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
    let global_max = radius
        .data
        .par_chunks(w)
        .map(|row| row.iter().copied().fold(0.5f32, f32::max))
        .reduce(|| 0.5f32, f32::max);
    if global_max <= 0.5 {
        // Every disc is the pixel itself: the pinhole image.
        out.data.copy_from_slice(&sharp.data);
        return;
    }
    // Row prefix sums (f64: differences of long sums must stay exact).
    s.prefix.clear();
    s.prefix.resize(h * (w + 1), [0.0; 2]);
    s.prefix
        .par_chunks_mut(w + 1)
        .zip(sharp.data.par_chunks(w))
        .for_each(|(p, row)| {
            let mut acc = 0.0f64;
            for (e, &v) in p.iter_mut().zip(row) {
                *e = [acc, v as f64];
                acc += v as f64;
            }
            if let Some(last) = p.last_mut() {
                *last = [acc, 0.0];
            }
        });
    s.inv_area.clear();
    s.inv_area.resize(w * h, 0.0);
    s.inv_area
        .par_chunks_mut(w)
        .zip(radius.data.par_chunks(w))
        .for_each(|(ia, rs)| {
            for (a, &r) in ia.iter_mut().zip(rs) {
                *a = 1.0 / (std::f32::consts::PI * r * r).max(1.0);
            }
        });
    // Tile statistics and plans.
    let (tx, ty) = (w.div_ceil(TILE), h.div_ceil(TILE));
    s.tile_rmax.clear();
    s.tile_rmin.clear();
    s.tile_rmax.resize(tx * ty, 0.5);
    s.tile_rmin.resize(tx * ty, f32::MAX);
    s.tile_rmax
        .par_chunks_mut(tx)
        .zip(s.tile_rmin.par_chunks_mut(tx))
        .zip(radius.data.par_chunks(TILE * w))
        .for_each(|((rmax, rmin), band)| {
            for row in band.chunks_exact(w) {
                for ((hi_t, lo_t), chunk) in
                    rmax.iter_mut().zip(rmin.iter_mut()).zip(row.chunks(TILE))
                {
                    let (lo, hi) = chunk
                        .iter()
                        .fold((f32::MAX, 0.5f32), |(lo, hi), &r| (lo.min(r), hi.max(r)));
                    *hi_t = hi_t.max(hi);
                    *lo_t = lo_t.min(lo);
                }
            }
        });
    let reach_tiles = ((global_max + 1.0) / TILE as f32).ceil() as isize;
    // Pixel gap between two tiles' rectangles `|di|, |dj|` tiles apart.
    let span = reach_tiles as usize + 1;
    s.tile_gap.clear();
    for dj in 0..span {
        for di in 0..span {
            let gx = (di.saturating_sub(1) * TILE) as f32;
            let gy = (dj.saturating_sub(1) * TILE) as f32;
            s.tile_gap.push((gx * gx + gy * gy).sqrt());
        }
    }
    s.tile_plan.clear();
    s.tile_plan.resize(tx * ty, (0.5, true));
    let (tile_rmax, tile_rmin, tile_gap) = (&s.tile_rmax, &s.tile_rmin, &s.tile_gap);
    s.tile_plan
        .par_chunks_mut(tx)
        .enumerate()
        .for_each(|(j, plan_row)| {
            let j = j as isize;
            for (i, slot) in plan_row.iter_mut().enumerate() {
                let i = i as isize;
                let mut rmax = tile_rmax[(j as usize) * tx + i as usize];
                let mut rmin = tile_rmin[(j as usize) * tx + i as usize];
                for dj in -reach_tiles..=reach_tiles {
                    let jj = j + dj;
                    if jj < 0 || jj >= ty as isize {
                        continue;
                    }
                    for di in -reach_tiles..=reach_tiles {
                        let ii = i + di;
                        if ii < 0 || ii >= tx as isize {
                            continue;
                        }
                        let k = jj as usize * tx + ii as usize;
                        let gap = tile_gap[dj.unsigned_abs() * span + di.unsigned_abs()];
                        if tile_rmax[k] + 1.0 >= gap {
                            rmax = rmax.max(tile_rmax[k]);
                            rmin = rmin.min(tile_rmin[k]);
                        }
                    }
                }
                *slot = (rmax, rmax - rmin <= tolerance_px);
            }
        });
    s.chords.ensure(global_max + 1.0);
    let (prefix, inv_area, plan, chords) = (&s.prefix, &s.inv_area, &s.tile_plan, &s.chords);
    out.data
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(y, out_row)| {
            for (x, o) in out_row.iter_mut().enumerate() {
                let (reach, smooth) = plan[(y / TILE) * tx + x / TILE];
                *o = if smooth {
                    disc_prefix(sharp, prefix, chords, radius.data[y * w + x], x, y)
                } else {
                    disc_occlusion(sharp, depth, radius, inv_area, reach, x, y)
                };
            }
        });
}

/// Constant-radius disc. Row `dy` gets the chord the disc has on average
/// over the row's band `[dy − ½, dy + ½]` (two-point Gauss quadrature), so
/// each row carries the disc's area in it; the chord is integrated exactly
/// (fractional end pixels) from the prefix sums.
#[inline]
fn disc_prefix(
    sharp: &Image<f32>,
    prefix: &[[f64; 2]],
    chords: &ChordTable,
    r: f32,
    x: usize,
    y: usize,
) -> f32 {
    let (w, h) = (sharp.width, sharp.height);
    let rows = (r + 0.5) as usize; // r > 0: truncation is floor
    // Chord half-widths for |dy| = 0..=rows, interpolated between the two
    // tabulated radii around r (slices: no per-row index arithmetic).
    let (i, f) = chords.locate(r);
    let lo = chords
        .data
        .get(i * chords.stride..i * chords.stride + rows + 1);
    let hi = chords
        .data
        .get((i + 1) * chords.stride..(i + 1) * chords.stride + rows + 1);
    let (Some(lo), Some(hi)) = (lo, hi) else {
        return sharp.data.get(y * w + x).copied().unwrap_or(0.0);
    };
    let (mut sum, mut weight) = (0.0f64, 0.0f64);
    let cx = x as f64 + 0.5;
    let row = |yy: usize| prefix.get(yy * (w + 1)..(yy + 1) * (w + 1));
    // Prefix value at a fractional position s = k + frac ∈ [0, w].
    let at = |p: &[[f64; 2]], k: usize, frac: f64| p.get(k).map_or(0.0, |&[acc, v]| acc + frac * v);
    // Rows y − t and y + t share the chord: its ends are located once.
    for (t, (&a0, &b0)) in lo.iter().zip(hi).enumerate() {
        let hw = (a0 + f * (b0 - a0)) as f64;
        let a = (cx - hw).max(0.0);
        let b = (cx + hw).min(w as f64);
        if b <= a {
            continue;
        }
        let (ka, kb) = (a as usize, b as usize); // ≥ 0: truncation is floor
        let (fa, fb) = (a - ka as f64, b - kb as f64);
        let mut add = |p: &[[f64; 2]]| {
            sum += at(p, kb, fb) - at(p, ka, fa);
            weight += b - a;
        };
        if t <= y
            && let Some(p) = row(y - t)
        {
            add(p);
        }
        if t > 0
            && y + t < h
            && let Some(p) = row(y + t)
        {
            add(p);
        }
    }
    if weight > 0.0 {
        (sum / weight) as f32
    } else {
        sharp.data.get(y * w + x).copied().unwrap_or(0.0)
    }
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
    // Every sample that can reach p has r_q ≤ reach (the tile plan), so a
    // tap farther than reach + ½ weighs exactly 0: rows are clipped to that
    // disc, then padded to whole lanes (the padding taps weigh 0 too).
    let reach2 = (reach + 0.5) * (reach + 0.5);
    let zfar = zp / FRONT_RATIO;
    // Structure-of-arrays lanes of eight so the compiler vectorises the
    // taps (one scalar accumulator would serialise them); the order of
    // additions is fixed, so results stay bit-reproducible.
    let mut acc = [0.0f32; 7];
    let mut l_wf = [0.0f32; LANES];
    let mut l_cf = [0.0f32; LANES];
    let mut l_ws = [0.0f32; LANES];
    let mut l_cs = [0.0f32; LANES];
    let mut l_wb = [0.0f32; LANES];
    let mut l_cb = [0.0f32; LANES];
    let mut l_in = [0.0f32; LANES];
    let mut offs = [0.0f32; LANES];
    for (l, o) in offs.iter_mut().enumerate() {
        *o = l as f32;
    }
    for dy in -rw..=rw {
        let yy = y as isize + dy;
        if yy < 0 || yy >= h as isize {
            continue;
        }
        let base = yy as usize * w;
        let dy2 = (dy * dy) as f32;
        if dy2 > reach2 {
            continue;
        }
        let half = (reach2 - dy2).sqrt() as usize; // ≥ 0: truncation is floor
        let x0 = x.saturating_sub(half);
        let x1 = (x + half).min(w - 1);
        let pad = (LANES - (x1 - x0 + 1) % LANES) % LANES;
        let right = pad.min(w - 1 - x1);
        let (x0, x1) = (x0.saturating_sub(pad - right), x1 + right);
        let cs = &sharp.data[base + x0..=base + x1];
        let zs = &depth.data[base + x0..=base + x1];
        let rs = &radius.data[base + x0..=base + x1];
        let ia = &inv_area[base + x0..=base + x1];
        let dx0 = x0 as f32 - x as f32;
        let mut chunks = cs
            .chunks_exact(LANES)
            .zip(zs.chunks_exact(LANES))
            .zip(rs.chunks_exact(LANES).zip(ia.chunks_exact(LANES)));
        let mut k = 0usize;
        for ((c8, z8), (r8, a8)) in chunks.by_ref() {
            let base_dx = dx0 + k as f32;
            for l in 0..LANES {
                let dx = base_dx + offs[l];
                let d = (dx * dx + dy2).sqrt();
                let (c, z, r, a) = (c8[l], z8[l], r8[l], a8[l]);
                let front = if z < zlim { 1.0f32 } else { 0.0 };
                let behind = if z > zfar { 1.0f32 } else { 0.0 };
                let same = 1.0 - front - behind;
                let own = (r - d + 0.5).clamp(0.0, 1.0) * a;
                let within_p = (rp - d + 0.5).clamp(0.0, 1.0);
                let wf = own * front;
                let ws = own * same;
                let wb = within_p * behind;
                l_wf[l] += wf;
                l_cf[l] += wf * c;
                l_ws[l] += ws;
                l_cs[l] += ws * c;
                l_wb[l] += wb;
                l_cb[l] += wb * c;
                l_in[l] += within_p;
            }
            k += LANES;
        }
        let rest = cs.len() - k;
        for j in 0..rest {
            let dx = dx0 + (k + j) as f32;
            let t = tap(
                (dx * dx + dy2).sqrt(),
                cs[k + j],
                zs[k + j],
                rs[k + j],
                ia[k + j],
                rp,
                zlim,
                zfar,
            );
            for (a, v) in acc.iter_mut().zip(t) {
                *a += v;
            }
        }
    }
    for (a, lane) in acc
        .iter_mut()
        .zip([&l_wf, &l_cf, &l_ws, &l_cs, &l_wb, &l_cb, &l_in])
    {
        *a += lane.iter().sum::<f32>();
    }
    let [wf, cf, ws, cs, wb, cb, inside] = acc;
    // Fraction of p's own disc inside the image: coverage sums are
    // relative to it, so layers do not thin out at the image border.
    let clip = (inside * inv_area[i]).clamp(1e-6, 1.0);
    let own = sharp.data[i];
    let same = if ws > 0.0 { cs / ws } else { own };
    // The part of p's view its own layer does not fill sees what lies
    // behind it (the background past a blurred silhouette).
    let alpha_s = (ws / clip).min(1.0);
    let layer = if wb > 0.0 {
        alpha_s * same + (1.0 - alpha_s) * (cb / wb)
    } else {
        same
    };
    if wf > 0.0 {
        let alpha_f = (wf / clip).min(1.0);
        alpha_f * (cf / wf) + (1.0 - alpha_f) * layer
    } else {
        layer
    }
}

/// One sample's contributions `[front w, front w·c, same w, same w·c,
/// behind w, behind w·c, p's own disc coverage]` to the pixel at distance `d`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn tap(d: f32, c: f32, z: f32, r: f32, ia: f32, rp: f32, zlim: f32, zfar: f32) -> [f32; 7] {
    let front = z < zlim;
    let behind = z > zfar;
    // Front and same-layer samples spread by their own disc (energy
    // normalised); samples behind only fill in where p's own layer leaves
    // a gap, searched within p's own disc.
    let own = (r - d + 0.5).clamp(0.0, 1.0) * ia;
    let within_p = (rp - d + 0.5).clamp(0.0, 1.0);
    let wf = if front { own } else { 0.0 };
    let ws = if !front && !behind { own } else { 0.0 };
    let wb = if behind { within_p } else { 0.0 };
    [wf, wf * c, ws, ws * c, wb, wb * c, within_p]
}
