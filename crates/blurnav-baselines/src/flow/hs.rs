//! Coarse-to-fine Horn–Schunck optical flow with warping.
//!
//! Written here rather than taken from a crate: no well-kept pure-Rust crate
//! computes dense optical flow (imageproc has none; `opencv` needs the C++
//! library, `rustflow` wraps C++ code and has not been released since 2020). The method is the classical one:
//! brightness constancy linearised around the current flow, a quadratic
//! smoothness term, solved per level by block successive over-relaxation,
//! with the second image re-warped between solves and the flow carried from
//! coarse to fine levels of a binomial (Gaussian) pyramid so that displacements of many
//! pixels are found.

use blurnav_core::{ConfigError, Image, check_positive};
use serde::{Deserialize, Serialize};

use crate::BaselineError;
use crate::error::{check_finite_frame, check_image};

/// Over-relaxation factor of the block SOR solver. The Horn–Schunck system
/// is symmetric positive definite, so any value in (0, 2) converges; 1.8
/// reaches in 15 sweeps what Gauss–Seidel (1.0) does not in 30 here.
const SOR_OMEGA: f32 = 1.8;

/// The coarsest pyramid level keeps at least this many pixels on its short
/// side; levels below that are skipped (they carry no usable texture).
const MIN_LEVEL_SIDE_PX: usize = 8;

/// Configuration of the Horn–Schunck solver.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HornSchunckConfig {
    /// Smoothness weight α (dimensionless: luminance is divided by the first
    /// frame's mean, so gradients are in "fractions of the mean per pixel").
    /// Larger is smoother and better conditioned; much below 0.1 the
    /// solution turns unstable where the texture is nearly one-directional.
    /// Default 0.3.
    pub smoothness: f32,
    /// Number of pyramid levels including the full one (each halves the
    /// size; levels whose short side would fall below 8 px are skipped).
    /// Default 4, enough for displacements of ~10 px at the finest level.
    pub pyramid_levels: u32,
    /// Times the second frame is re-warped by the current flow per level
    /// (each re-linearises the brightness constancy). Default 2.
    pub warps_per_level: u32,
    /// SOR sweeps per warp. Default 15.
    pub iterations_per_warp: u32,
}

impl Default for HornSchunckConfig {
    fn default() -> Self {
        Self {
            smoothness: 0.3,
            pyramid_levels: 4,
            warps_per_level: 2,
            iterations_per_warp: 15,
        }
    }
}

impl HornSchunckConfig {
    /// α > 0 and every count ≥ 1.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("smoothness", f64::from(self.smoothness))?;
        for (field, value) in [
            ("pyramid_levels", self.pyramid_levels),
            ("warps_per_level", self.warps_per_level),
            ("iterations_per_warp", self.iterations_per_warp),
        ] {
            if value == 0 {
                return Err(ConfigError::new(field, "must be at least 1, got 0"));
            }
        }
        Ok(())
    }
}

/// One pyramid level: both frames (normalised, smoothed) and the flow.
#[derive(Debug, Clone, Default)]
struct Level {
    w: usize,
    h: usize,
    a: Vec<f32>,
    b: Vec<f32>,
    u: Vec<f32>,
    v: Vec<f32>,
}

/// Dense optical flow between two frames of the same size.
///
/// The flow `(u, v)` at pixel `x` is the displacement, in pixels, of the
/// scene point seen at `x` in the first frame: `second(x + (u, v)) ≈
/// first(x)`. Buffers are kept between calls; after the first call at a
/// given size nothing is allocated.
#[derive(Debug, Clone)]
pub struct HornSchunck {
    config: HornSchunckConfig,
    levels: Vec<Level>,
    // Scratch at the finest level's size.
    warped: Vec<f32>,
    ix: Vec<f32>,
    iy: Vec<f32>,
    c: Vec<f32>,
    inv_den: Vec<f32>,
    tmp: Vec<f32>,
}

impl HornSchunck {
    /// A solver with a validated `config`.
    pub fn new(config: HornSchunckConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            levels: Vec::new(),
            warped: Vec::new(),
            ix: Vec::new(),
            iy: Vec::new(),
            c: Vec::new(),
            inv_den: Vec::new(),
            tmp: Vec::new(),
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &HornSchunckConfig {
        &self.config
    }

    /// Width of the last flow field, pixels.
    pub fn width(&self) -> usize {
        self.levels.first().map_or(0, |l| l.w)
    }

    /// Height of the last flow field, pixels.
    pub fn height(&self) -> usize {
        self.levels.first().map_or(0, |l| l.h)
    }

    /// Horizontal flow of the last call, pixels, row-major.
    pub fn flow_u(&self) -> &[f32] {
        self.levels.first().map_or(&[], |l| &l.u)
    }

    /// Vertical flow (image y down) of the last call, pixels, row-major.
    pub fn flow_v(&self) -> &[f32] {
        self.levels.first().map_or(&[], |l| &l.v)
    }

    /// Flow from `first` to `second` (same size, finite luminance of any
    /// scale: both are divided by `first`'s mean).
    pub fn compute(
        &mut self,
        first: &Image<f32>,
        second: &Image<f32>,
    ) -> Result<(), BaselineError> {
        check_image("first frame", first, first.width, first.height)?;
        check_image("second frame", second, first.width, first.height)?;
        check_finite_frame("first frame", &first.data)?;
        check_finite_frame("second frame", &second.data)?;
        if first.width < 2 || first.height < 2 {
            return Err(BaselineError::TooSmall {
                what: "flow frames",
                width: first.width,
                height: first.height,
                min_px: 2,
            });
        }
        self.prepare(first.width, first.height);
        let n = first.data.len();
        let mean = first.data.iter().map(|&x| f64::from(x)).sum::<f64>() / n as f64;
        // A black frame has no texture; any scale gives zero flow then.
        let scale = if mean > 1e-12 {
            (1.0 / mean) as f32
        } else {
            1.0
        };
        let (w, h) = (first.width, first.height);
        let level0 = &mut self.levels[0];
        smooth_121(&first.data, scale, w, h, &mut self.tmp, &mut level0.a);
        smooth_121(&second.data, scale, w, h, &mut self.tmp, &mut level0.b);
        for k in 1..self.levels.len() {
            let (fine, coarse) = self.levels.split_at_mut(k);
            let (fine, coarse) = (&fine[k - 1], &mut coarse[0]);
            let (fw, fh, cw, ch) = (fine.w, fine.h, coarse.w, coarse.h);
            pyramid_down(&fine.a, fw, fh, cw, ch, &mut self.tmp, &mut coarse.a);
            pyramid_down(&fine.b, fw, fh, cw, ch, &mut self.tmp, &mut coarse.b);
        }
        let alpha2 = self.config.smoothness * self.config.smoothness;
        for k in (0..self.levels.len()).rev() {
            let (fine, coarse) = self.levels.split_at_mut(k + 1);
            let level = &mut fine[k];
            match coarse.first() {
                Some(c) => upsample_flow(c, level),
                None => {
                    level.u.fill(0.0);
                    level.v.fill(0.0);
                }
            }
            for _ in 0..self.config.warps_per_level {
                let m = level.w * level.h;
                linearise(
                    level,
                    alpha2,
                    &mut self.warped[..m],
                    &mut self.ix[..m],
                    &mut self.iy[..m],
                    &mut self.c[..m],
                    &mut self.inv_den[..m],
                );
                for _ in 0..self.config.iterations_per_warp {
                    sor_sweep(
                        level,
                        &self.ix[..m],
                        &self.iy[..m],
                        &self.c[..m],
                        &self.inv_den[..m],
                    );
                }
            }
        }
        Ok(())
    }

    /// Size the pyramid for a `w × h` input (no allocation when unchanged).
    fn prepare(&mut self, w: usize, h: usize) {
        let wanted = self.config.pyramid_levels as usize;
        let level_sizes = std::iter::successors(Some((w, h)), |&(pw, ph)| {
            let (cw, ch) = (pw / 2, ph / 2);
            (cw.min(ch) >= MIN_LEVEL_SIDE_PX).then_some((cw, ch))
        })
        .take(wanted);
        if self.levels.len() == level_sizes.clone().count()
            && self
                .levels
                .iter()
                .zip(level_sizes.clone())
                .all(|(l, (sw, sh))| l.w == sw && l.h == sh)
        {
            return;
        }
        self.levels = level_sizes
            .map(|(lw, lh)| Level {
                w: lw,
                h: lh,
                a: vec![0.0; lw * lh],
                b: vec![0.0; lw * lh],
                u: vec![0.0; lw * lh],
                v: vec![0.0; lw * lh],
            })
            .collect();
        for buf in [
            &mut self.warped,
            &mut self.ix,
            &mut self.iy,
            &mut self.c,
            &mut self.inv_den,
            &mut self.tmp,
        ] {
            buf.clear();
            buf.resize(w * h, 0.0);
        }
    }
}

/// `dst = scale · (src ⊛ [1 2 1]/4 ⊗ [1 2 1]/4)`, edges replicated. A light
/// pre-blur: Horn–Schunck's linearisation wants smooth images.
fn smooth_121(src: &[f32], scale: f32, w: usize, h: usize, tmp: &mut [f32], dst: &mut [f32]) {
    let s = 0.25 * scale;
    for y in 0..h {
        let row = &src[y * w..(y + 1) * w];
        let out = &mut tmp[y * w..(y + 1) * w];
        for x in 0..w {
            let l = row[x.saturating_sub(1)];
            let r = row[(x + 1).min(w - 1)];
            out[x] = s * (l + 2.0 * row[x] + r);
        }
    }
    for y in 0..h {
        let up = &tmp[y.saturating_sub(1) * w..][..w];
        let mid = &tmp[y * w..][..w];
        let dn = &tmp[(y + 1).min(h - 1) * w..][..w];
        let out = &mut dst[y * w..(y + 1) * w];
        for x in 0..w {
            out[x] = 0.25 * (up[x] + 2.0 * mid[x] + dn[x]);
        }
    }
}

/// Halve the resolution with the binomial `[1 3 3 1]/8` in both directions
/// (centred between the two fine pixels each coarse pixel covers, so coarse
/// pixel `x` sits at fine `2x + 0.5`): a `cw × ch` level (an odd last row or
/// column is dropped). The blur keeps textures finer than the coarse grid
/// from aliasing into false motion at the coarse levels.
fn pyramid_down(
    fine: &[f32],
    fw: usize,
    fh: usize,
    cw: usize,
    ch: usize,
    tmp: &mut [f32],
    coarse: &mut [f32],
) {
    const K: [f32; 4] = [1.0 / 8.0, 3.0 / 8.0, 3.0 / 8.0, 1.0 / 8.0];
    // Horizontal pass at the coarse columns only: tmp is fh × cw.
    for y in 0..fh {
        let row = &fine[y * fw..(y + 1) * fw];
        for x in 0..cw {
            let cx = 2 * x as isize;
            let mut acc = 0.0;
            for (t, k) in K.iter().enumerate() {
                let sx = (cx + t as isize - 1).clamp(0, fw as isize - 1) as usize;
                acc += k * row[sx];
            }
            tmp[y * cw + x] = acc;
        }
    }
    for y in 0..ch {
        let cy = 2 * y as isize;
        let out = &mut coarse[y * cw..(y + 1) * cw];
        out.fill(0.0);
        for (t, k) in K.iter().enumerate() {
            let sy = (cy + t as isize - 1).clamp(0, fh as isize - 1) as usize;
            for (o, &v) in out.iter_mut().zip(&tmp[sy * cw..(sy + 1) * cw]) {
                *o += k * v;
            }
        }
    }
}

/// Bilinear sample of `img` at `(x, y)` (pixel centres at integers),
/// coordinates clamped to the image.
#[inline]
fn bilinear(img: &[f32], w: usize, h: usize, x: f32, y: f32) -> f32 {
    let x = x.clamp(0.0, (w - 1) as f32);
    let y = y.clamp(0.0, (h - 1) as f32);
    let x0 = (x as usize).min(w.saturating_sub(2));
    let y0 = (y as usize).min(h.saturating_sub(2));
    let x1 = (x0 + 1).min(w - 1);
    let y1 = (y0 + 1).min(h - 1);
    let fx = x - x0 as f32;
    let fy = y - y0 as f32;
    let top = img[y0 * w + x0] * (1.0 - fx) + img[y0 * w + x1] * fx;
    let bot = img[y1 * w + x0] * (1.0 - fx) + img[y1 * w + x1] * fx;
    top * (1.0 - fy) + bot * fy
}

/// Initialise `fine`'s flow from the next coarser level: bilinear in space,
/// scaled by the size ratio.
fn upsample_flow(coarse: &Level, fine: &mut Level) {
    let sx = coarse.w as f32 / fine.w as f32;
    let sy = coarse.h as f32 / fine.h as f32;
    for y in 0..fine.h {
        let cy = (y as f32 + 0.5) * sy - 0.5;
        for x in 0..fine.w {
            let cx = (x as f32 + 0.5) * sx - 0.5;
            let i = y * fine.w + x;
            fine.u[i] = bilinear(&coarse.u, coarse.w, coarse.h, cx, cy) / sx;
            fine.v[i] = bilinear(&coarse.v, coarse.w, coarse.h, cx, cy) / sy;
        }
    }
}

/// Warp the second frame by the current flow and linearise brightness
/// constancy around it: the residual at pixel i is
/// `ix·u + iy·v + c` with `c = It − ix·u₀ − iy·v₀`. Pixels that warp out of
/// the frame get no data term (the smoothness term fills them in).
fn linearise(
    level: &Level,
    alpha2: f32,
    warped: &mut [f32],
    ix: &mut [f32],
    iy: &mut [f32],
    c: &mut [f32],
    inv_den: &mut [f32],
) {
    let (w, h) = (level.w, level.h);
    let (xmax, ymax) = ((w - 1) as f32, (h - 1) as f32);
    // `warped` holds the mean of both frames (for gradients); `c` holds It
    // with NaN marking pixels without data until the second pass.
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let sx = x as f32 + level.u[i];
            let sy = y as f32 + level.v[i];
            // The derivative stencil needs two pixels on each side: the
            // outer band gets no data term (a one-sided gradient there is
            // biased and would drag the flow off).
            let inner = x >= 2 && y >= 2 && x + 2 < w && y + 2 < h;
            if inner && (0.0..=xmax).contains(&sx) && (0.0..=ymax).contains(&sy) {
                let bw = bilinear(&level.b, w, h, sx, sy);
                warped[i] = 0.5 * (level.a[i] + bw);
                c[i] = bw - level.a[i];
            } else {
                warped[i] = level.a[i];
                c[i] = f32::NAN;
            }
        }
    }
    for y in 0..h {
        let rows = [
            y.saturating_sub(2),
            y.saturating_sub(1),
            (y + 1).min(h - 1),
            (y + 2).min(h - 1),
        ];
        for x in 0..w {
            let i = y * w + x;
            let it = c[i];
            let smooth = alpha2 * neighbour_count(x, y, w, h) as f32 / 4.0;
            if it.is_nan() {
                ix[i] = 0.0;
                iy[i] = 0.0;
                c[i] = 0.0;
                inv_den[i] = 1.0 / smooth;
                continue;
            }
            let row = &warped[y * w..(y + 1) * w];
            let (xm2, xm1) = (x.saturating_sub(2), x.saturating_sub(1));
            let (xp1, xp2) = ((x + 1).min(w - 1), (x + 2).min(w - 1));
            // Fourth-order central differences: sub-pixel accuracy on the
            // band-limited textures the renderer produces.
            let gx = (row[xm2] - 8.0 * row[xm1] + 8.0 * row[xp1] - row[xp2]) / 12.0;
            let gy = (warped[rows[0] * w + x] - 8.0 * warped[rows[1] * w + x]
                + 8.0 * warped[rows[2] * w + x]
                - warped[rows[3] * w + x])
                / 12.0;
            ix[i] = gx;
            iy[i] = gy;
            c[i] = it - gx * level.u[i] - gy * level.v[i];
            inv_den[i] = 1.0 / (smooth + gx * gx + gy * gy);
        }
    }
}

/// Number of 4-neighbours pixel `(x, y)` has inside a `w × h` grid.
#[inline]
fn neighbour_count(x: usize, y: usize, w: usize, h: usize) -> usize {
    usize::from(x > 0) + usize::from(x + 1 < w) + usize::from(y > 0) + usize::from(y + 1 < h)
}

/// One red-black block-SOR sweep of the Horn–Schunck equations
/// `u = ū − ix·(ix·ū + iy·v̄ + c)/(α²·n/4 + ix² + iy²)` (and likewise v),
/// with ū the mean of the n ≤ 4 neighbours inside the grid: the exact
/// per-pixel solve of the energy `Σ (ix·u + iy·v + c)² + (α²/4)·Σ_edges
/// |Δflow|²`, so over-relaxation converges at the borders too. Red-black
/// order (all pixels with even `x + y`, then all odd) converges like
/// Gauss–Seidel but has no dependency between neighbouring updates, so the
/// loop pipelines; the result does not depend on any thread order.
fn sor_sweep(level: &mut Level, ix: &[f32], iy: &[f32], c: &[f32], inv_den: &[f32]) {
    let (w, h) = (level.w, level.h);
    let (u, v) = (&mut level.u[..], &mut level.v[..]);
    let coef = Coefficients { ix, iy, c, inv_den };
    for colour in 0..2 {
        for y in 0..h {
            let first = (y + colour) % 2;
            if y == 0 || y + 1 == h || w < 3 {
                for x in (first..w).step_by(2) {
                    update_border(u, v, &coef, x, y, w, h);
                }
                continue;
            }
            if first == 0 {
                update_border(u, v, &coef, 0, y, w, h);
            }
            if (w - 1) % 2 == first {
                update_border(u, v, &coef, w - 1, y, w, h);
            }
            let start = if first == 0 { 2 } else { 1 };
            update_interior_row(u, v, &coef, y, w, start);
        }
    }
}

/// The linearised data term of one warp, per pixel.
struct Coefficients<'a> {
    ix: &'a [f32],
    iy: &'a [f32],
    c: &'a [f32],
    inv_den: &'a [f32],
}

impl Coefficients<'_> {
    /// The SOR step at pixel `i` given the neighbour means.
    #[inline(always)]
    fn step(&self, i: usize, u: f32, v: f32, ubar: f32, vbar: f32) -> (f32, f32) {
        let (ix, iy) = (self.ix[i], self.iy[i]);
        let t = (ix * ubar + iy * vbar + self.c[i]) * self.inv_den[i];
        (
            u + SOR_OMEGA * (ubar - ix * t - u),
            v + SOR_OMEGA * (vbar - iy * t - v),
        )
    }
}

/// Update `(x, y)` on the grid's edge: only the neighbours inside count.
fn update_border(
    u: &mut [f32],
    v: &mut [f32],
    coef: &Coefficients<'_>,
    x: usize,
    y: usize,
    w: usize,
    h: usize,
) {
    let i = y * w + x;
    let (mut su, mut sv, mut n) = (0.0, 0.0, 0.0);
    let mut add = |j: usize| {
        su += u[j];
        sv += v[j];
        n += 1.0;
    };
    if x > 0 {
        add(i - 1);
    }
    if x + 1 < w {
        add(i + 1);
    }
    if y > 0 {
        add(i - w);
    }
    if y + 1 < h {
        add(i + w);
    }
    if n == 0.0 {
        return; // a 1×1 grid: nothing to smooth towards
    }
    let (nu, nv) = coef.step(i, u[i], v[i], su / n, sv / n);
    u[i] = nu;
    v[i] = nv;
}

/// Update every second pixel of interior row `y` from `start` up to `w − 2`.
fn update_interior_row(
    u: &mut [f32],
    v: &mut [f32],
    coef: &Coefficients<'_>,
    y: usize,
    w: usize,
    start: usize,
) {
    let (u_before, u_rest) = u.split_at_mut(y * w);
    let (v_before, v_rest) = v.split_at_mut(y * w);
    let (u_up, v_up) = (&u_before[(y - 1) * w..], &v_before[(y - 1) * w..]);
    let (u_mid, u_after) = u_rest.split_at_mut(w);
    let (v_mid, v_after) = v_rest.split_at_mut(w);
    let (u_dn, v_dn) = (&u_after[..w], &v_after[..w]);
    let row = y * w;
    for x in (start..w - 1).step_by(2) {
        let ubar = 0.25 * (u_mid[x - 1] + u_mid[x + 1] + u_up[x] + u_dn[x]);
        let vbar = 0.25 * (v_mid[x - 1] + v_mid[x + 1] + v_up[x] + v_dn[x]);
        let (nu, nv) = coef.step(row + x, u_mid[x], v_mid[x], ubar, vbar);
        u_mid[x] = nu;
        v_mid[x] = nv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A smooth band-limited texture (a few sinusoids, wavelengths 9–40 px)
    /// sampled exactly at `(x − dx, y − dy)`: the second frame of a pure
    /// translation by `(dx, dy)`.
    fn texture(w: usize, h: usize, dx: f64, dy: f64) -> Image<f32> {
        let waves = [
            (23.0, 0.3, 0.0, 0.10),
            (17.0, 1.9, 1.0, 0.08),
            (31.0, 2.6, 2.0, 0.10),
            (11.0, 0.9, 0.5, 0.05),
            (40.0, 4.0, 1.5, 0.06),
            (9.0, 3.3, 2.5, 0.03),
        ];
        let mut img = Image::new(w, h, 0.0f32);
        for y in 0..h {
            for x in 0..w {
                let (px, py) = (x as f64 - dx, y as f64 - dy);
                let mut value = 0.5;
                for (lambda, theta, phase, amp) in waves {
                    let k = std::f64::consts::TAU / lambda;
                    value +=
                        amp * (k * (px * f64::cos(theta) + py * f64::sin(theta)) + phase).sin();
                }
                *img.at_mut(x, y) = value as f32;
            }
        }
        img
    }

    fn interior_error(hs: &HornSchunck, want: (f64, f64), margin: usize) -> (f64, f64) {
        let (w, h) = (hs.width(), hs.height());
        let (mut max_err, mut sum) = (0.0f64, 0.0);
        let mut n = 0;
        for y in margin..h - margin {
            for x in margin..w - margin {
                let i = y * w + x;
                let e = (f64::from(hs.flow_u()[i]) - want.0)
                    .abs()
                    .max((f64::from(hs.flow_v()[i]) - want.1).abs());
                max_err = max_err.max(e);
                sum += e;
                n += 1;
            }
        }
        (max_err, sum / n as f64)
    }

    #[test]
    fn recovers_a_subpixel_translation() {
        let (w, h) = (160, 120);
        let a = texture(w, h, 0.0, 0.0);
        let b = texture(w, h, 1.3, -0.7);
        let mut hs = HornSchunck::new(HornSchunckConfig::default()).unwrap();
        hs.compute(&a, &b).unwrap();
        let (max_err, mean_err) = interior_error(&hs, (1.3, -0.7), 8);
        assert!(max_err < 0.1, "max error {max_err} px, mean {mean_err}");
    }

    #[test]
    fn recovers_a_large_translation_through_the_pyramid() {
        let (w, h) = (160, 120);
        let a = texture(w, h, 0.0, 0.0);
        let b = texture(w, h, -6.4, 4.2);
        let mut hs = HornSchunck::new(HornSchunckConfig::default()).unwrap();
        hs.compute(&a, &b).unwrap();
        let (max_err, mean_err) = interior_error(&hs, (-6.4, 4.2), 12);
        assert!(max_err < 0.1, "max error {max_err} px, mean {mean_err}");
        // Without the pyramid the linearisation reaches 7 px only in places.
        let one_level = HornSchunckConfig {
            pyramid_levels: 1,
            ..HornSchunckConfig::default()
        };
        let mut flat = HornSchunck::new(one_level).unwrap();
        flat.compute(&a, &b).unwrap();
        let (flat_max, flat_mean) = interior_error(&flat, (-6.4, 4.2), 12);
        assert!(
            flat_mean > 3.0 * mean_err && flat_max > 0.2,
            "single level: max {flat_max} mean {flat_mean}; pyramid: max {max_err} mean {mean_err}"
        );
    }

    #[test]
    fn identical_frames_give_zero_flow_and_buffers_are_reused() {
        let a = texture(64, 48, 0.0, 0.0);
        let mut hs = HornSchunck::new(HornSchunckConfig::default()).unwrap();
        hs.compute(&a, &a).unwrap();
        let ptr = hs.flow_u().as_ptr();
        hs.compute(&a, &a).unwrap();
        assert_eq!(ptr, hs.flow_u().as_ptr(), "reallocated");
        assert!(
            hs.flow_u()
                .iter()
                .chain(hs.flow_v())
                .all(|f| f.abs() < 1e-6)
        );
    }

    #[test]
    fn rejects_bad_frames_and_config() {
        let mut hs = HornSchunck::new(HornSchunckConfig::default()).unwrap();
        let a = Image::new(16, 16, 1.0f32);
        let mut b = a.clone();
        b.data[7] = f32::NAN;
        assert!(matches!(
            hs.compute(&a, &b),
            Err(BaselineError::NonFiniteFrame { index: 7, .. })
        ));
        assert!(matches!(
            hs.compute(&a, &Image::new(8, 16, 1.0)),
            Err(BaselineError::SizeMismatch { .. })
        ));
        let bad = HornSchunckConfig {
            iterations_per_warp: 0,
            ..HornSchunckConfig::default()
        };
        assert_eq!(
            HornSchunck::new(bad).unwrap_err().field,
            "iterations_per_warp"
        );
        let bad = HornSchunckConfig {
            smoothness: 0.0,
            ..HornSchunckConfig::default()
        };
        assert_eq!(HornSchunck::new(bad).unwrap_err().field, "smoothness");
    }
}
