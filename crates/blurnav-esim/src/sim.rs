//! The pixel model and its driver, [`EventSimulator`].
//!
//! Layout: the sensor is split into bands of rows. Each band owns its
//! pixels' state (structure of arrays) and a scratch list of the events it
//! produced in the current interval, in pixel order, plus a histogram of
//! their integer time offsets. Bands run in parallel (rayon); the merge is
//! a stable counting sort by time offset that visits bands in row order,
//! so the output order — time, then pixel index `y·width + x`, then the
//! order of the events within the pixel — does not depend on the thread
//! count.
//!
//! The fast path (no refractory period, no noise, Δt ≤ 65 ms): per row, a SIMD
//! pass moves every pixel to its new level and applies up to two
//! threshold crossings without branches (f32 times), then an emit pass
//! appends one candidate event per crossing slot and advances the length
//! by "fired", so nothing branches on whether a pixel fired. Refractory
//! period, noise and longer intervals take a scalar per-pixel path with
//! f64 times.

use blurnav_core::{EventBuffer, EventLabel, Image};
use rayon::prelude::*;

use crate::config::{EsimConfig, NoiseConfig, Photoreceptor};
use crate::error::EsimError;
use crate::hash::{Stream, exponential, hash, normal, unit};

/// Longest interval between two samples, µs (the per-interval clock is 32-bit).
pub const MAX_STEP_US: i64 = u32::MAX as i64;

/// Bands per sensor (fewer on short sensors): enough for load balance on
/// a few cores, few enough that the per-band histograms stay small.
const TARGET_BANDS: usize = 32;

/// Counting sort is used while `bins × bands` stays under this plus four
/// bins per pixel; longer intervals fall back to a stable comparison sort.
const HIST_BUDGET: usize = 1 << 16;

/// Events emitted (and suppressed) so far, by mechanism.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EventCounts {
    /// Threshold crossings of the signal.
    pub signal: u64,
    /// Shot-noise events.
    pub shot: u64,
    /// Leak events.
    pub leak: u64,
    /// Hot-pixel events.
    pub hot: u64,
    /// Noise events dropped because they fell in a refractory period.
    pub suppressed_noise: u64,
}

impl EventCounts {
    /// All emitted events.
    pub fn total(&self) -> u64 {
        self.signal + self.shot + self.leak + self.hot
    }

    fn add(&mut self, o: &EventCounts) {
        self.signal += o.signal;
        self.shot += o.shot;
        self.leak += o.leak;
        self.hot += o.hot;
        self.suppressed_noise += o.suppressed_noise;
    }

    fn count(&mut self, label: EventLabel) {
        match label {
            EventLabel::Signal => self.signal += 1,
            EventLabel::Shot => self.shot += 1,
            EventLabel::Leak => self.leak += 1,
            EventLabel::Hot => self.hot += 1,
        }
    }
}

/// The pixel model with its parameters in the form the inner loop wants.
#[derive(Debug, Clone, Copy)]
struct Model {
    photoreceptor: Photoreceptor,
    log_epsilon: f32,
    lin_log_t: f32,
    lin_log_ln_t: f32,
    lin_log_inv_t: f32,
    refractory_us: i64,
    /// `2π · f_c` at luminance 1 (rad/µs) and the dark luminance `d`;
    /// `None` when the low-pass is off.
    lowpass: Option<(f64, f64)>,
    noise: bool,
}

impl Model {
    fn new(c: &EsimConfig) -> Self {
        let t = c.lin_log_threshold as f32;
        Self {
            photoreceptor: c.photoreceptor,
            log_epsilon: c.log_epsilon as f32,
            lin_log_t: t,
            lin_log_ln_t: t.ln(),
            lin_log_inv_t: 1.0 / t,
            refractory_us: c.refractory_period_us,
            lowpass: (c.lowpass_cutoff_hz > 0.0).then_some((
                std::f64::consts::TAU * c.lowpass_cutoff_hz * 1e-6,
                c.lowpass_dark_luminance,
            )),
            noise: c.noise.any(),
        }
    }

    /// Photoreceptor output of one row (negative luminance counts as 0).
    #[inline]
    fn log_row(&self, input: &[f32], out: &mut [f32]) {
        match self.photoreceptor {
            Photoreceptor::Log => {
                let eps = self.log_epsilon;
                for (o, &i) in out.iter_mut().zip(input) {
                    *o = fast_ln(i.max(0.0) + eps);
                }
            }
            Photoreceptor::LinLog => {
                let (t, ln_t, inv_t) = (self.lin_log_t, self.lin_log_ln_t, self.lin_log_inv_t);
                for (o, &i) in out.iter_mut().zip(input) {
                    let v = i.max(0.0);
                    let lin = ln_t + (v - t) * inv_t;
                    // fast_ln of a tiny v is garbage but finite; it is not selected.
                    let lg = fast_ln(v.max(t));
                    *o = if v >= t { lg } else { lin };
                }
            }
        }
    }

    /// Photoreceptor output of one value.
    #[cfg(test)]
    fn log_one(&self, i: f32) -> f32 {
        let mut o = [0.0f32];
        self.log_row(&[i], &mut o);
        o[0]
    }
}

/// Natural log for positive, finite, normal `x`, accurate to a few f32
/// ulps. Written out (instead of `f32::ln`, an out-of-line libm call) so
/// the per-row photoreceptor loop vectorises.
#[inline(always)]
fn fast_ln(x: f32) -> f32 {
    const SQRT_HALF_BITS: i32 = 0x3f35_04f3;
    let bits = x.to_bits() as i32;
    // x = 2^e · m with m in [√½, √2).
    let off = bits.wrapping_sub(SQRT_HALF_BITS);
    let e = off >> 23;
    let m = f32::from_bits(((off & 0x007f_ffff) + SQRT_HALF_BITS) as u32);
    // ln m = 2·atanh(s), s = (m − 1)/(m + 1), |s| < 0.172.
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let p = s * (2.0 + s2 * (2.0 / 3.0 + s2 * (0.4 + s2 * (2.0 / 7.0 + s2 * (2.0 / 9.0)))));
    e as f32 * std::f32::consts::LN_2 + p
}

/// One pixel's signal state, as the general (refractory, noise) path
/// handles it; the bands store it as [`PixelState`].
#[derive(Debug, Clone, Copy, Default)]
struct Pixel {
    /// Reference level L_ref (log units). While a random-phase reset is
    /// pending it holds the phase in [0, 1) instead.
    l_ref: f32,
    /// Log signal (after the low-pass, if on) at the previous sample.
    l_prev: f32,
    /// This pixel's ON threshold.
    c_on: f32,
    /// This pixel's OFF threshold.
    c_off: f32,
}

/// The signal state of a band's pixels, one array per field (structure of
/// arrays) so the per-row crossing pass runs on SIMD lanes.
#[derive(Debug, Clone, Default)]
struct PixelState {
    /// Reference level L_ref (log units). While a random-phase reset is
    /// pending it holds the phase in [0, 1) instead.
    l_ref: Vec<f32>,
    /// Log signal (after the low-pass, if on) at the previous sample.
    l_prev: Vec<f32>,
    /// ON thresholds.
    c_on: Vec<f32>,
    /// OFF thresholds (positive).
    c_off: Vec<f32>,
}

impl PixelState {
    fn get(&self, i: usize) -> Option<Pixel> {
        Some(Pixel {
            l_ref: *self.l_ref.get(i)?,
            l_prev: *self.l_prev.get(i)?,
            c_on: *self.c_on.get(i)?,
            c_off: *self.c_off.get(i)?,
        })
    }

    fn set(&mut self, i: usize, p: &Pixel) {
        if let (Some(r), Some(l)) = (self.l_ref.get_mut(i), self.l_prev.get_mut(i)) {
            *r = p.l_ref;
            *l = p.l_prev;
        }
    }

    /// Turn the pending random phases of the pixels `rr` (in `l_ref`) into
    /// reference levels, now that their new log signal `l1_row` tells which
    /// way each moves: the phase is the fraction of the way to the
    /// threshold in that direction, the steady state of a pixel under
    /// monotone motion.
    fn place_phase_row(&mut self, rr: std::ops::Range<usize>, l1_row: &[f32]) {
        let refs = self.l_ref.get_mut(rr.clone()).unwrap_or_default();
        let prevs = self.l_prev.get(rr.clone()).unwrap_or_default();
        let ons = self.c_on.get(rr.clone()).unwrap_or_default();
        let offs = self.c_off.get(rr).unwrap_or_default();
        for ((((lr, &lp), &con), &coff), &l1) in
            refs.iter_mut().zip(prevs).zip(ons).zip(offs).zip(l1_row)
        {
            let u = *lr;
            *lr = if l1 >= lp {
                lp - u * con
            } else {
                lp + u * coff
            };
        }
    }

    fn push(&mut self, p: Pixel) {
        self.l_ref.push(p.l_ref);
        self.l_prev.push(p.l_prev);
        self.c_on.push(p.c_on);
        self.c_off.push(p.c_off);
    }
}

/// Noise clocks of one pixel, times in µs since the last reset.
#[derive(Debug, Clone, Copy)]
struct NoisePixel {
    next_any_us: f64,
    next_shot_us: f64,
    next_leak_us: f64,
    next_hot_us: f64,
    /// Mean shot events per µs; 0 = none.
    shot_rate_per_us: f64,
    /// Leak period, µs; ∞ = none.
    leak_period_us: f64,
    /// Hot-pixel period, µs; ∞ = not hot.
    hot_period_us: f64,
    shot_draws: u64,
}

impl Pixel {
    /// Pixel `pix` (index `y·width + x`) before its first reset: its ON and
    /// OFF thresholds drawn from Normal(C, σ_C), clipped at the floor. The
    /// two normals share their pair of hashes in swapped roles.
    fn drawn(config: &EsimConfig, seed: u64, pix: u64) -> Self {
        let draw = |stream_a, stream_b, nominal: f64| {
            let z = normal(hash(seed, stream_a, pix, 0), hash(seed, stream_b, pix, 0));
            (nominal + config.threshold_sigma * z).max(config.threshold_floor) as f32
        };
        Self {
            l_ref: 0.0,
            l_prev: 0.0,
            c_on: draw(
                Stream::ThresholdOn,
                Stream::ThresholdOff,
                config.contrast_threshold_on,
            ),
            c_off: draw(
                Stream::ThresholdOff,
                Stream::ThresholdOn,
                config.contrast_threshold_off,
            ),
        }
    }
}

impl NoisePixel {
    /// Pixel `pix`'s noise mechanisms: shot and leak rates spread
    /// log-normally around the means (mean preserved), hot or not; its
    /// clocks start at the first reset.
    fn drawn(nz: &NoiseConfig, seed: u64, pix: u64) -> Self {
        let s = nz.rate_spread_log;
        let spread = |stream_a, stream_b| {
            let z = normal(hash(seed, stream_a, pix, 1), hash(seed, stream_b, pix, 1));
            (s * z - 0.5 * s * s).exp()
        };
        let shot_hz = nz.shot_rate_hz * spread(Stream::ShotRate, Stream::LeakRate);
        let leak_hz = nz.leak_rate_hz * spread(Stream::LeakRate, Stream::ShotRate);
        let hot = unit(hash(seed, Stream::Hot, pix, 0)) < nz.hot_pixel_fraction;
        Self {
            next_any_us: f64::INFINITY,
            next_shot_us: f64::INFINITY,
            next_leak_us: f64::INFINITY,
            next_hot_us: f64::INFINITY,
            shot_rate_per_us: shot_hz * 1e-6,
            leak_period_us: if leak_hz > 0.0 {
                1e6 / leak_hz
            } else {
                f64::INFINITY
            },
            hot_period_us: if hot {
                1e6 / nz.hot_pixel_rate_hz
            } else {
                f64::INFINITY
            },
            shot_draws: 0,
        }
    }
}

/// An event as the bands produce it, before the merge: 8 bytes, because
/// every event is written once here and read once by the merge. Bits
/// 0–31: time after the interval start, µs, in `[1, Δt]`; bits 32–61: the
/// code `(r << 16 | x) << 3 | meta`, r = row within the band (< 2^11, see
/// [`TARGET_BANDS`]), meta bit 0: polarity (1 = ON), bits 1–2: label;
/// bits 62–63: zero.
#[derive(Debug, Clone, Copy, Default)]
struct RawEvent(u64);

/// Code bits of a [`RawEvent`].
const CODE_MASK: u32 = (1 << 30) - 1;

impl RawEvent {
    #[inline(always)]
    fn new(t_off: u32, code: u32) -> Self {
        Self(u64::from(t_off) | u64::from(code & CODE_MASK) << 32)
    }

    #[inline(always)]
    fn t_off(self) -> u32 {
        self.0 as u32
    }

    #[inline(always)]
    fn code(self) -> u32 {
        (self.0 >> 32) as u32 & CODE_MASK
    }
}

#[inline(always)]
fn raw_code(r: usize, x: usize) -> u32 {
    ((r as u32) << 16 | x as u32) << 3
}

/// A band's events of the current interval. The buffer is kept filled
/// (`buf.len()` ≥ `len`) so the inner loop can store a candidate event at
/// `len` unconditionally and advance `len` only when the pixel fired:
/// no branch on "did it fire", which is a coin flip on textured input.
#[derive(Debug, Clone, Default)]
struct RawBuf {
    buf: Vec<RawEvent>,
    len: usize,
}

impl RawBuf {
    fn clear(&mut self) {
        self.len = 0;
    }

    fn events(&self) -> &[RawEvent] {
        self.buf.get(..self.len).unwrap_or(&[])
    }

    /// Room for `n` more events written by index.
    #[inline]
    fn reserve_slots(&mut self, n: usize) {
        let need = self.len + n;
        if self.buf.len() < need {
            self.buf
                .resize(need.max(2 * self.buf.len()), RawEvent::default());
        }
    }

    #[inline]
    fn push(&mut self, e: RawEvent) {
        self.reserve_slots(1);
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = e;
        }
        self.len += 1;
    }
}

#[derive(Debug, Clone, Copy)]
struct NoiseEvent {
    t_rel_us: f64,
    label: EventLabel,
    on: bool,
}

/// Per-call parameters shared by all bands.
#[derive(Debug, Clone, Copy)]
struct Step {
    t0_us: i64,
    dt_us: u32,
    /// `t0` in µs since the last reset (the noise clocks' origin).
    t0_rel_us: f64,
    pending_phase: bool,
    use_hist: bool,
    noise_seed: u64,
}

#[derive(Debug, Clone)]
struct Band {
    row0: usize,
    rows: usize,
    width: usize,
    px: PixelState,
    /// Earliest time each pixel may fire again, µs (absolute); only kept
    /// when the refractory period is on.
    ready_us: Vec<i64>,
    /// Empty when noise is off.
    noise: Vec<NoisePixel>,
    /// `noise[i].next_any_us`, kept apart so the per-pixel check reads 8
    /// bytes instead of a 64-byte record.
    noise_next_us: Vec<f64>,
    log_row: Vec<f32>,
    /// Row scratch of the crossing pass: the previous log signal and the
    /// times and flags of the first two crossings (see [`crossing_pass`]).
    l0_row: Vec<f32>,
    tf_row: Vec<u32>,
    tf2_row: Vec<u32>,
    raw: RawBuf,
    /// Events per time offset `0..=Δt` of the current interval (counted
    /// from `raw` once the band is done: one increment per event rather
    /// than a branch-free one per pixel), turned into write cursors by the
    /// merge. Empty when the interval is too long for a counting sort.
    hist: Vec<u32>,
    noise_events: Vec<NoiseEvent>,
    counts: EventCounts,
}

#[inline(always)]
fn meta(on: bool, label: EventLabel) -> u8 {
    on as u8 | ((label as u8) << 1)
}

fn label_from_meta(m: u8) -> EventLabel {
    match (m >> 1) & 3 {
        0 => EventLabel::Signal,
        1 => EventLabel::Shot,
        2 => EventLabel::Leak,
        _ => EventLabel::Hot,
    }
}

impl Band {
    /// The band of `rows` rows from `row0` of a `width`-wide sensor, its
    /// pixels' thresholds (and noise rates) drawn from `seed`.
    fn new(
        row0: usize,
        rows: usize,
        width: usize,
        config: &EsimConfig,
        model: &Model,
        seed: u64,
    ) -> Self {
        let n = rows * width;
        let mut px = PixelState::default();
        let mut noise = Vec::new();
        for i in 0..n {
            let pix = (row0 * width + i) as u64;
            px.push(Pixel::drawn(config, seed, pix));
            if model.noise {
                noise.push(NoisePixel::drawn(&config.noise, seed, pix));
            }
        }
        Self {
            row0,
            rows,
            width,
            px,
            ready_us: if model.refractory_us > 0 {
                vec![i64::MIN; n]
            } else {
                Vec::new()
            },
            noise_next_us: vec![f64::INFINITY; noise.len()],
            noise,
            log_row: vec![0.0; width],
            l0_row: vec![0.0; width],
            tf_row: vec![0; width],
            tf2_row: vec![0; width],
            raw: RawBuf::default(),
            hist: Vec::new(),
            noise_events: Vec::new(),
            counts: EventCounts::default(),
        }
    }

    fn row_range(&self, r: usize) -> std::ops::Range<usize> {
        r * self.width..(r + 1) * self.width
    }

    /// Set every pixel's level from `lum`; `phase` = Some(seed) stores a
    /// random phase for the next `advance` to turn into a reference.
    fn reset(&mut self, model: &Model, lum: &Image<f32>, phase_seed: Option<u64>) {
        let w = self.width;
        for r in 0..self.rows {
            let y = self.row0 + r;
            let mut log_row = std::mem::take(&mut self.log_row);
            model.log_row(lum.row(y), &mut log_row);
            let rr = self.row_range(r);
            let refs = self.px.l_ref.get_mut(rr.clone()).unwrap_or_default();
            let prevs = self.px.l_prev.get_mut(rr).unwrap_or_default();
            for (x, ((lr, lp), &l)) in refs.iter_mut().zip(prevs).zip(&log_row).enumerate() {
                *lp = l;
                *lr = match phase_seed {
                    None => l,
                    Some(s) => unit(hash(s, Stream::Phase, (y * w + x) as u64, 0)) as f32,
                };
            }
            self.log_row = log_row;
        }
        self.ready_us.fill(i64::MIN);
    }

    fn reset_noise(&mut self, noise_seed: u64) {
        let w = self.width;
        for (i, n) in self.noise.iter_mut().enumerate() {
            let pix = (self.row0 * w + i) as u64;
            n.shot_draws = 0;
            n.next_shot_us = if n.shot_rate_per_us > 0.0 {
                exponential(hash(noise_seed, Stream::Shot, pix, 0)) / n.shot_rate_per_us
            } else {
                f64::INFINITY
            };
            n.next_leak_us = unit(hash(noise_seed, Stream::LeakPhase, pix, 0)) * n.leak_period_us;
            n.next_hot_us = unit(hash(noise_seed, Stream::HotPhase, pix, 0)) * n.hot_period_us;
            // 0 · ∞ is NaN: a pixel without the mechanism never fires.
            if n.next_leak_us.is_nan() {
                n.next_leak_us = f64::INFINITY;
            }
            if n.next_hot_us.is_nan() {
                n.next_hot_us = f64::INFINITY;
            }
            n.next_any_us = n.next_shot_us.min(n.next_leak_us).min(n.next_hot_us);
            if let Some(t) = self.noise_next_us.get_mut(i) {
                *t = n.next_any_us;
            }
        }
    }

    fn process(&mut self, model: &Model, lum: &Image<f32>, step: &Step) {
        self.raw.clear();
        self.hist.clear();
        if step.use_hist {
            self.hist.resize(step.dt_us as usize + 1, 0);
        }
        let mut log_row = std::mem::take(&mut self.log_row);
        let dt_f = step.dt_us as f64;
        let fast = model.refractory_us == 0 && !model.noise;
        for r in 0..self.rows {
            let y = self.row0 + r;
            let input = lum.row(y);
            model.log_row(input, &mut log_row);
            let w = self.width;
            let rr = r * w..(r + 1) * w;
            if let Some(lowpass) = model.lowpass {
                let prevs = self.px.l_prev.get(rr.clone()).unwrap_or_default();
                lowpass_row(lowpass, dt_f, input, prevs, &mut log_row);
            }
            if step.pending_phase {
                self.px.place_phase_row(rr, &log_row);
            }
            if fast {
                self.row_fast(r, &log_row, step);
            } else {
                self.row_general(model, r, &log_row, step);
            }
        }
        self.log_row = log_row;
        if step.use_hist {
            for e in self.raw.events() {
                if let Some(h) = self.hist.get_mut(e.t_off() as usize) {
                    *h += 1;
                }
            }
        }
    }

    /// No refractory period, no noise: the common case. Two passes: the
    /// crossing pass ([`crossing_pass`], SIMD, no branches) moves every
    /// pixel to `l1` and applies its first crossing; the emit pass stores
    /// every pixel's candidate event at the end of `raw` and advances the
    /// length by "fired" (0 or 1), so nothing branches on whether a pixel
    /// fired, and skips runs of pixels where nothing fired. Pixels that
    /// cross more than one level are finished by [`more_crossings`].
    /// Intervals longer than [`F32_TIME_MAX_US`] take the scalar f64 path.
    #[inline(never)]
    fn row_fast(&mut self, r: usize, log_row: &[f32], step: &Step) {
        let w = self.width;
        let rr = r * w..(r + 1) * w;
        let dt_us = step.dt_us;
        let start = self.raw.len;
        let px = &mut self.px;
        let (Some(l_ref), Some(l_prev), Some(c_on), Some(c_off)) = (
            px.l_ref.get_mut(rr.clone()),
            px.l_prev.get_mut(rr.clone()),
            px.c_on.get(rr.clone()),
            px.c_off.get(rr),
        ) else {
            return;
        };
        let raw = &mut self.raw;
        if dt_us > F32_TIME_MAX_US {
            row_fast_f64(r, log_row, (l_ref, l_prev), (c_on, c_off), dt_us, raw);
        } else {
            self.l0_row.resize(w, 0.0);
            self.tf_row.resize(w, 0);
            self.tf2_row.resize(w, 0);
            crossing_pass(
                log_row,
                l_ref,
                l_prev,
                c_on,
                c_off,
                dt_us,
                &mut self.l0_row,
                &mut self.tf_row,
                &mut self.tf2_row,
            );
            let crossings = RowCrossings {
                r,
                l0: &self.l0_row,
                l1: log_row,
                tf: &self.tf_row,
                tf2: &self.tf2_row,
                c_on,
                c_off,
            };
            emit_crossings(&crossings, l_ref, dt_us as f32, raw);
        }
        self.counts.signal += (raw.len - start) as u64;
    }

    /// Refractory period and/or noise on.
    fn row_general(&mut self, model: &Model, r: usize, log_row: &[f32], step: &Step) {
        let w = self.width;
        let y = self.row0 + r;
        let t1_rel = step.t0_rel_us + f64::from(step.dt_us);
        for (x, &l1) in log_row.iter().enumerate() {
            let i = r * w + x;
            // Most pixels neither cross a threshold nor have a noise event
            // due in an interval; for them the general path below only
            // moves the previous sample, so take that shortcut first.
            let noise_due = self.noise_next_us.get(i).is_some_and(|&t| t <= t1_rel);
            let px = &mut self.px;
            if !noise_due
                && let (Some(&lr), Some(lp), Some(&con), Some(&coff)) = (
                    px.l_ref.get(i),
                    px.l_prev.get_mut(i),
                    px.c_on.get(i),
                    px.c_off.get(i),
                )
                && stays_inside(lr, con, coff, *lp, l1)
            {
                *lp = l1;
                continue;
            }
            self.noise_events.clear();
            if let Some(next) = self.noise_next_us.get_mut(i)
                && *next <= t1_rel
                && let Some(n) = self.noise.get_mut(i)
            {
                gather_noise(n, (y * w + x) as u64, step, t1_rel, &mut self.noise_events);
                *next = n.next_any_us;
            }
            let code = raw_code(r, x);
            let ready = self.ready_us.get(i).copied().unwrap_or(i64::MIN);
            let Some(mut p) = self.px.get(i) else {
                continue;
            };
            if model.refractory_us == 0 && self.noise_events.is_empty() {
                let before = self.raw.len;
                pixel_fast(&mut p, l1, code, step.dt_us, &mut self.raw);
                self.px.set(i, &p);
                self.counts.signal += (self.raw.len - before) as u64;
                continue;
            }
            let ready = pixel_general(
                &mut p,
                l1,
                ready,
                model.refractory_us,
                &self.noise_events,
                step,
                code,
                &mut self.raw,
                &mut self.counts,
            );
            self.px.set(i, &p);
            if let Some(rd) = self.ready_us.get_mut(i) {
                *rd = ready;
            }
        }
    }
}

/// Whether a pixel whose log signal moves linearly from `l0` to `l1`
/// stays strictly between its thresholds `l_ref + c_on` and `l_ref − c_off`
/// all the way, with a few ulps to spare for the rounding of
/// [`pixel_general`]'s interpolation: such a pixel fires no signal event in
/// the interval, whatever its refractory state.
#[inline(always)]
fn stays_inside(l_ref: f32, c_on: f32, c_off: f32, l0: f32, l1: f32) -> bool {
    let (on, off) = (l_ref + c_on, l_ref - c_off);
    let (lo, hi) = (l0.min(l1), l0.max(l1));
    let scale = on.abs().max(off.abs()) + lo.abs().max(hi.abs());
    let slack = 8.0 * f32::EPSILON * scale;
    off + slack < lo && hi + slack < on
}

/// The photoreceptor low-pass of one row: each pixel's log signal `l`
/// moves from its previous value towards the new one by
/// `α = 1 − exp(−Δt·2π·f_c(I))`, with the cut-off scaled by luminance
/// (`(2π·f_c at luminance 1, dark luminance d)` in `lowpass`).
#[inline]
fn lowpass_row(
    (two_pi_f, dark): (f64, f64),
    dt_us: f64,
    input: &[f32],
    prevs: &[f32],
    l: &mut [f32],
) {
    // Where `Δt·2π·f_c ≥ 18`, `exp(−Δt·2π·f_c) < 2⁻²⁵` and α rounds to
    // exactly 1 in f32: skipping `exp_m1` there changes no bit. The
    // darkest pixel has the lowest cut-off, so one test covers the row
    // (the gap between two closed-loop windows is such an interval).
    let settled = |fc: f64| dt_us * fc >= 18.0;
    if settled(two_pi_f * dark / (1.0 + dark)) {
        for (l, &lp) in l.iter_mut().zip(prevs) {
            *l = lp + (*l - lp);
        }
        return;
    }
    for ((l, &lp), &i) in l.iter_mut().zip(prevs).zip(input) {
        let fc = two_pi_f * (f64::from(i.max(0.0)) + dark) / (1.0 + dark);
        let alpha = if settled(fc) {
            1.0
        } else {
            -(-dt_us * fc).exp_m1() as f32
        };
        *l = lp + alpha * (*l - lp);
    }
}

/// [`Band::row_fast`] for an interval longer than [`F32_TIME_MAX_US`]:
/// pixel by pixel in f64 time arithmetic.
#[inline(always)]
fn row_fast_f64(
    r: usize,
    log_row: &[f32],
    (l_ref, l_prev): (&mut [f32], &mut [f32]),
    (c_on, c_off): (&[f32], &[f32]),
    dt_us: u32,
    raw: &mut RawBuf,
) {
    for (x, (((lr, lp), (&con, &coff)), &l1)) in l_ref
        .iter_mut()
        .zip(l_prev.iter_mut())
        .zip(c_on.iter().zip(c_off))
        .zip(log_row)
        .enumerate()
    {
        let mut p = Pixel {
            l_ref: *lr,
            l_prev: *lp,
            c_on: con,
            c_off: coff,
        };
        pixel_fast(&mut p, l1, raw_code(r, x), dt_us, raw);
        (*lr, *lp) = (p.l_ref, p.l_prev);
    }
}

/// One band row after the [`crossing_pass`]: what the emit pass reads.
struct RowCrossings<'a> {
    /// The row within the band.
    r: usize,
    /// Log signal at the previous and the new sample.
    l0: &'a [f32],
    l1: &'a [f32],
    /// The first and second crossing of each pixel (`TF_*` words).
    tf: &'a [u32],
    tf2: &'a [u32],
    c_on: &'a [f32],
    c_off: &'a [f32],
}

/// The emit pass of [`Band::row_fast`]: every pixel's candidate events
/// stored at the end of `raw`, the length advanced by "fired" (0 or 1),
/// runs of [`EMIT_CHUNK`] pixels where nothing fired skipped; pixels that
/// cross more than two levels finished by [`more_crossings`].
#[inline(always)]
fn emit_crossings(row: &RowCrossings<'_>, l_ref: &mut [f32], dt: f32, raw: &mut RawBuf) {
    for (k, (tf1s, tf2s)) in row
        .tf
        .chunks(EMIT_CHUNK)
        .zip(row.tf2.chunks(EMIT_CHUNK))
        .enumerate()
    {
        let any = tf1s.iter().fold(0, |a, &f| a | f);
        if any & TF_FIRES == 0 {
            continue;
        }
        let code0 = raw_code(row.r, k * EMIT_CHUNK);
        if any & TF_MORE == 0 {
            // Two slots per pixel: the stores below cannot miss, and
            // the length lives in a register.
            raw.reserve_slots(2 * EMIT_CHUNK);
            let mut len = raw.len;
            let buf = &mut raw.buf[..];
            for (j, (&a, &b)) in tf1s.iter().zip(tf2s).enumerate() {
                let code = u64::from((code0 + ((j as u32) << 3)) | (a >> TF_ON_SHIFT & 1)) << 32;
                if let Some(slot) = buf.get_mut(len) {
                    *slot = RawEvent(code | u64::from(a & TF_TIME));
                }
                len += (a >> TF_FIRES_SHIFT) as usize & 1;
                if let Some(slot) = buf.get_mut(len) {
                    *slot = RawEvent(code | u64::from(b & TF_TIME));
                }
                len += (b >> TF_FIRES_SHIFT) as usize & 1;
            }
            raw.len = len;
            continue;
        }
        // Some pixel crosses three levels or more: one at a time.
        for (j, (&a, &b)) in tf1s.iter().zip(tf2s).enumerate() {
            let code = (code0 + ((j as u32) << 3)) | (a >> TF_ON_SHIFT & 1);
            for tf in [a, b] {
                if tf & TF_FIRES != 0 {
                    raw.push(RawEvent::new(tf & TF_TIME, code));
                }
            }
            let x = k * EMIT_CHUNK + j;
            if a & TF_MORE != 0
                && let (Some(lr), Some(&l0), Some(&l1), Some(&con), Some(&coff)) = (
                    l_ref.get_mut(x),
                    row.l0.get(x),
                    row.l1.get(x),
                    row.c_on.get(x),
                    row.c_off.get(x),
                )
            {
                let c = if code & 1 != 0 { con } else { -coff };
                more_crossings(lr, l0, l1, c, dt, code, raw);
            }
        }
    }
}

/// Pixels per run of the emit pass (a run where nothing fired is skipped).
const EMIT_CHUNK: usize = 16;

/// Longest interval for which [`crossing_pass`] computes crossing times in
/// f32, µs: there the time's rounding error stays under 0.01 µs (relative
/// error ~2^-23 of Δt), so a stamp can differ from exact arithmetic only
/// where the crossing falls within 0.01 µs of a tick. Longer intervals use
/// the f64 path.
const F32_TIME_MAX_US: u32 = 1 << 16;

/// [`crossing_pass`] output per pixel and crossing: the time offset in the
/// low bits, then the flags: fired, (first crossing only) first event ON
/// and more than two crossings.
const TF_TIME: u32 = (1 << 29) - 1;
const TF_FIRES_SHIFT: u32 = 29;
const TF_ON_SHIFT: u32 = 30;
const TF_FIRES: u32 = 1 << TF_FIRES_SHIFT;
const TF_MORE: u32 = 1 << 31;

/// Moves every pixel of a row to its new log signal `l1` and applies its
/// first two threshold crossings, if any: `L_ref` becomes the last level
/// crossed, `l0_row` gets the previous signal, `tf_row` and `tf2_row` the
/// two crossings' time offsets (µs in `[1, Δt]`, meaningless where it did
/// not fire) with the `TF_*` flags. Two, because a pixel on a strong edge
/// often crosses twice in a sample interval; a third crossing is rare and
/// left to
/// [`more_crossings`]. Straight-line f32 code with 32-bit outputs on
/// equal-length slices, so it compiles to 4-lane SIMD (64-bit outputs
/// would halve the lanes); a scalar float select would compile to a jump
/// on x86, and whether a textured pixel fires is a coin flip that the
/// branch predictor loses. Needs Δt ≤ [`F32_TIME_MAX_US`].
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn crossing_pass(
    l1_row: &[f32],
    l_ref: &mut [f32],
    l_prev: &mut [f32],
    c_on: &[f32],
    c_off: &[f32],
    dt_us: u32,
    l0_row: &mut [f32],
    tf_row: &mut [u32],
    tf2_row: &mut [u32],
) {
    let dt = dt_us as f32;
    let n = l1_row
        .len()
        .min(l_ref.len())
        .min(l_prev.len())
        .min(c_on.len())
        .min(c_off.len())
        .min(l0_row.len())
        .min(tf_row.len())
        .min(tf2_row.len());
    // Re-slicing to one length lets the compiler drop the bounds checks.
    let (l1_row, l_ref, l_prev) = (&l1_row[..n], &mut l_ref[..n], &mut l_prev[..n]);
    let (c_on, c_off) = (&c_on[..n], &c_off[..n]);
    let (l0_row, tf_row, tf2_row) = (&mut l0_row[..n], &mut tf_row[..n], &mut tf2_row[..n]);
    for i in 0..n {
        let l1 = l1_row[i];
        let l0 = l_prev[i];
        let lr = l_ref[i];
        l_prev[i] = l1;
        l0_row[i] = l0;
        let on = lr + c_on[i] <= l1;
        let c = if on { c_on[i] } else { -c_off[i] };
        // Crossing k (from 1) is at level L_ref + k·c.
        let beyond = |level: f32| (on & (level <= l1)) | (!on & (level >= l1));
        let level = lr + c;
        let next = level + c;
        let fires = on | (lr - c_off[i] >= l1);
        let fires2 = fires & beyond(next);
        let more = fires2 & beyond(next + c);
        l_ref[i] = if fires2 {
            next
        } else if fires {
            level
        } else {
            lr
        };
        tf_row[i] = crossing_time(level, l0, l1, dt)
            | u32::from(fires) << TF_FIRES_SHIFT
            | u32::from(on) << TF_ON_SHIFT
            | u32::from(more) << 31;
        tf2_row[i] = crossing_time(next, l0, l1, dt) | u32::from(fires2) << TF_FIRES_SHIFT;
    }
}

/// Time offset of the crossing of `level` on the linear ramp from `l0` at
/// 0 to `l1` at `dt` µs: the first µs tick at or after it, clamped into
/// `[1, dt]` (NaN, from a flat ramp, gives 1). Crossing k (from 1) is at
/// level `L_ref + k·c`, so the times of one pixel's crossings increase
/// with k. f32, `dt` ≤ [`F32_TIME_MAX_US`]; branch-free.
#[inline(always)]
fn crossing_time(level: f32, l0: f32, l1: f32, dt: f32) -> u32 {
    // 2^23: adding it to a float in [0, 2^23) rounds that float to an
    // integer, which then sits in the low mantissa bits.
    const ROUND: f32 = 8_388_608.0;
    let t = (level - l0) * (dt / (l1 - l0));
    // `if` rather than `max`/`min`: one SIMD max/min each, and a NaN
    // fails the first comparison.
    let t = if t > 1.0 { t } else { 1.0 };
    let t = if t < dt { t } else { dt };
    // ceil(t) with float arithmetic only: `as` conversions saturate and
    // compile to scalar code with branches.
    let nearest = (t + ROUND) - ROUND;
    let ceil = nearest + if nearest < t { 1.0 } else { 0.0 };
    (ceil + ROUND).to_bits() - ROUND.to_bits()
}

/// The third and later crossings of a pixel whose first two
/// [`crossing_pass`] applied: `l_ref` is the last level it crossed, `c`
/// the step (`+C_on` or `−C_off`).
#[cold]
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn more_crossings(l_ref: &mut f32, l0: f32, l1: f32, c: f32, dt: f32, code: u32, raw: &mut RawBuf) {
    let mut level = *l_ref + c;
    loop {
        let t_off = crossing_time(level, l0, l1, dt);
        raw.push(RawEvent::new(t_off, code));
        *l_ref = level;
        level += c;
        if (c > 0.0 && level > l1) || (c < 0.0 && level < l1) {
            break;
        }
    }
}

/// The event time for a crossing at `t_rel` µs after the interval start:
/// the first µs tick at or after it, clamped into `[1, Δt]` (NaN → 1).
#[inline(always)]
fn time_offset(t_rel: f64, dt_us: u32) -> u32 {
    // `ceil` by hand: without SSE4.1 `f64::ceil` is a libm call.
    let t = t_rel.max(1.0).min(f64::from(dt_us));
    let i = t as u32;
    i + u32::from(f64::from(i) < t)
}

/// One pixel over one interval without refractory period or noise events,
/// in f64 time arithmetic (any Δt): every crossing of `L_ref + k·C_on` (or
/// `− k·C_off`) between the previous sample and `l1`, at its linearly
/// interpolated time, appended to `raw`.
#[inline]
fn pixel_fast(p: &mut Pixel, l1: f32, code: u32, dt_us: u32, raw: &mut RawBuf) {
    let l0 = p.l_prev;
    p.l_prev = l1;
    let (c, on) = if p.l_ref + p.c_on <= l1 {
        (p.c_on, true)
    } else if p.l_ref - p.c_off >= l1 {
        (-p.c_off, false)
    } else {
        return;
    };
    // Crossing k (from 1) is at level L_ref + k·c, time
    // (L_ref + k·c − l0)·Δt/(l1 − l0): an arithmetic progression in time.
    let inv = f64::from(dt_us) / f64::from(l1 - l0);
    let mut level = p.l_ref + c;
    let mut t = f64::from(level - l0) * inv;
    let t_step = f64::from(c) * inv;
    let code = code | u32::from(on);
    loop {
        let t_off = time_offset(t, dt_us);
        raw.push(RawEvent::new(t_off, code));
        p.l_ref = level;
        level += c;
        t += t_step;
        if (on && level > l1) || (!on && level < l1) {
            break;
        }
    }
}

/// Append the noise events of one pixel in `(t0, t1]` to `out`, sorted by
/// time, and advance its clocks.
fn gather_noise(n: &mut NoisePixel, pix: u64, step: &Step, t1_rel: f64, out: &mut Vec<NoiseEvent>) {
    let t0 = step.t0_rel_us;
    while n.next_shot_us <= t1_rel {
        n.shot_draws += 1;
        let h = hash(step.noise_seed, Stream::Shot, pix, n.shot_draws);
        out.push(NoiseEvent {
            t_rel_us: n.next_shot_us - t0,
            label: EventLabel::Shot,
            on: h & 1 == 1,
        });
        n.next_shot_us += exponential(h) / n.shot_rate_per_us;
    }
    let mut periodic = |next_us: &mut f64, period_us: f64, label: EventLabel| {
        while *next_us <= t1_rel {
            out.push(NoiseEvent {
                t_rel_us: *next_us - t0,
                label,
                on: true,
            });
            *next_us += period_us;
        }
    };
    periodic(&mut n.next_leak_us, n.leak_period_us, EventLabel::Leak);
    periodic(&mut n.next_hot_us, n.hot_period_us, EventLabel::Hot);
    n.next_any_us = n.next_shot_us.min(n.next_leak_us).min(n.next_hot_us);
    out.sort_unstable_by(|a, b| {
        a.t_rel_us
            .total_cmp(&b.t_rel_us)
            .then((a.label as u8).cmp(&(b.label as u8)))
    });
}

/// One pixel over one interval with refractory period and noise: signal
/// crossings and noise events in time order; returns the new ready time.
#[allow(clippy::too_many_arguments)]
#[inline]
fn pixel_general(
    p: &mut Pixel,
    l1: f32,
    mut ready_us: i64,
    refractory_us: i64,
    noise: &[NoiseEvent],
    step: &Step,
    code: u32,
    raw: &mut RawBuf,
    counts: &mut EventCounts,
) -> i64 {
    let l0 = p.l_prev;
    p.l_prev = l1;
    let dt_us = step.dt_us;
    let dt_f = f64::from(dt_us);
    let slope = f64::from(l1 - l0);
    let inv = dt_f / slope;
    let mut next_noise = noise.iter().peekable();
    let mut emit = |t_off: u32, on: bool, label: EventLabel, counts: &mut EventCounts| {
        raw.push(RawEvent::new(t_off, code | u32::from(meta(on, label))));
        counts.count(label);
    };
    loop {
        // The pixel may fire from `start` on (µs after t0).
        let start = (ready_us.saturating_sub(step.t0_us)).max(0) as f64;
        let signal = if start > dt_f {
            None
        } else {
            let ls = (f64::from(l0) + slope * (start / dt_f)) as f32;
            if p.l_ref + p.c_on <= ls {
                // A crossing held back by the refractory period fires now.
                Some((start, true))
            } else if p.l_ref - p.c_off >= ls {
                Some((start, false))
            } else if p.l_ref + p.c_on <= l1 {
                Some(((f64::from(p.l_ref + p.c_on - l0) * inv).max(start), true))
            } else if p.l_ref - p.c_off >= l1 {
                Some(((f64::from(p.l_ref - p.c_off - l0) * inv).max(start), false))
            } else {
                None
            }
        };
        let noise_t = next_noise.peek().map(|n| n.t_rel_us);
        match (signal, noise_t) {
            (None, None) => break,
            (Some((t, on)), nt) if nt.is_none_or(|nt| t <= nt) => {
                let t_off = time_offset(t, dt_us);
                emit(t_off, on, EventLabel::Signal, counts);
                if on {
                    p.l_ref += p.c_on;
                } else {
                    p.l_ref -= p.c_off;
                }
                ready_us = step.t0_us + i64::from(t_off) + refractory_us;
            }
            _ => {
                let Some(n) = next_noise.next() else { break };
                let t_off = time_offset(n.t_rel_us, dt_us);
                let t_us = step.t0_us + i64::from(t_off);
                if refractory_us > 0 && t_us < ready_us {
                    counts.suppressed_noise += 1;
                } else {
                    emit(t_off, n.on, n.label, counts);
                    ready_us = t_us + refractory_us;
                }
            }
        }
    }
    ready_us
}

/// An event-camera emulator for a `width × height` sensor.
///
/// Feed it linear luminance frames: [`reset`](Self::reset) (or
/// [`reset_random_phase`](Self::reset_random_phase)) with the first, then
/// [`advance`](Self::advance) with each later one; each call appends the
/// events of the interval since the previous sample to a caller-owned
/// buffer. Per pixel the log signal is interpolated linearly between
/// samples, every threshold crossing fires one event at its interpolated
/// time (several per interval if the change is large), and the reference
/// moves by exactly the threshold.
#[derive(Debug, Clone)]
pub struct EventSimulator {
    width: usize,
    height: usize,
    config: EsimConfig,
    model: Model,
    seed: u64,
    bands: Vec<Band>,
    t_prev_us: Option<i64>,
    t_origin_us: i64,
    noise_seed: u64,
    pending_phase: bool,
    totals: EventCounts,
    /// The merge's scratch: this interval's events in time order.
    sort_scratch: Vec<SortedEvent>,
    /// Start of each time bin in `sort_scratch`, and the total.
    bin_start: Vec<u32>,
    /// The comparison-sort fallback's scratch.
    sort_pairs: Vec<(u32, SortedEvent)>,
    merge_tasks: Vec<MergeTask>,
}

/// The merge's time-sorted form of an event: `x | y << 16 | meta << 32`.
type SortedEvent = u64;

/// A band's raw event in the merge's form (`row0_shifted` = first row << 16).
#[inline(always)]
fn sorted_event(e: &RawEvent, row0_shifted: u32) -> SortedEvent {
    // (r << 16 | x) + row0 << 16 = y << 16 | x.
    let code = e.code();
    u64::from((code >> 3).wrapping_add(row0_shifted)) | u64::from(code & 7) << 32
}

/// One thread's share of the parallel scatter: the bins `[bin_lo, bin_hi)`,
/// which land in `[out_lo, …)` of the time-sorted scratch.
#[derive(Debug, Clone, Default)]
struct MergeTask {
    bin_lo: usize,
    bin_hi: usize,
    out_lo: usize,
    /// Write cursors, band-major: `bands × (bin_hi − bin_lo)`.
    cursors: Vec<u32>,
}

impl MergeTask {
    fn scatter(&mut self, out: &mut [SortedEvent], bands: &[Band]) {
        let nb = self.bin_hi - self.bin_lo;
        for (k, band) in bands.iter().enumerate() {
            let Some(cur) = self.cursors.get_mut(k * nb..(k + 1) * nb) else {
                continue;
            };
            let row0_shifted = (band.row0 as u32) << 16;
            for e in band.raw.events() {
                let b = (e.t_off() as usize).wrapping_sub(self.bin_lo);
                if let Some(c) = cur.get_mut(b) {
                    if let Some(dst) = out.get_mut((*c as usize).wrapping_sub(self.out_lo)) {
                        *dst = sorted_event(e, row0_shifted);
                    }
                    *c += 1;
                }
            }
        }
    }
}

/// Run the merge tasks in parallel on disjoint parts of `out` (recursive
/// halving with `rayon::join`: no allocation).
fn scatter_tasks(tasks: &mut [MergeTask], out: &mut [SortedEvent], bands: &[Band]) {
    match tasks {
        [] => {}
        [one] => one.scatter(out, bands),
        _ => {
            let mid = tasks.len() / 2;
            let split = (tasks[mid].out_lo - tasks[0].out_lo).min(out.len());
            let (ta, tb) = tasks.split_at_mut(mid);
            let (oa, ob) = out.split_at_mut(split);
            rayon::join(
                || scatter_tasks(ta, oa, bands),
                || scatter_tasks(tb, ob, bands),
            );
        }
    }
}

/// Events per block of the split into output arrays: small enough that a
/// block read four times stays in L1.
const SPLIT_BLOCK: usize = 2048;

/// Append the coordinates, polarities and labels of time-sorted events.
/// `all_signal`: no noise this interval, so the labels are a fill.
fn extend_fields(
    sorted: &[SortedEvent],
    x: &mut Vec<u16>,
    y: &mut Vec<u16>,
    on: &mut Vec<bool>,
    labels: &mut Vec<EventLabel>,
    all_signal: bool,
) {
    for block in sorted.chunks(SPLIT_BLOCK) {
        x.extend(block.iter().map(|&e| e as u16));
        y.extend(block.iter().map(|&e| (e >> 16) as u16));
        on.extend(block.iter().map(|&e| (e >> 32) & 1 == 1));
        if !all_signal {
            labels.extend(block.iter().map(|&e| label_from_meta((e >> 32) as u8)));
        }
    }
    if all_signal {
        labels.resize(labels.len() + sorted.len(), EventLabel::Signal);
    }
}

impl EventSimulator {
    /// A simulator with per-pixel thresholds (and noise rates) drawn from
    /// `seed`. Errors: an invalid config (field path `esim.…`), or a size
    /// that is zero or beyond 65 536 × 65 536 (event coordinates are u16).
    pub fn new(
        width: usize,
        height: usize,
        config: &EsimConfig,
        seed: u64,
    ) -> Result<Self, EsimError> {
        config.validate().map_err(|e| e.within("esim"))?;
        if width == 0 || height == 0 || width > 1 << 16 || height > 1 << 16 {
            return Err(EsimError::SensorSize {
                width,
                height,
                reason: "width and height must be in 1..=65536".into(),
            });
        }
        let model = Model::new(config);
        let band_rows = height.div_ceil(TARGET_BANDS).max(1);
        let mut bands = Vec::new();
        let mut row0 = 0;
        while row0 < height {
            let rows = band_rows.min(height - row0);
            bands.push(Band::new(row0, rows, width, config, &model, seed));
            row0 += rows;
        }
        Ok(Self {
            width,
            height,
            config: config.clone(),
            model,
            seed,
            bands,
            t_prev_us: None,
            t_origin_us: 0,
            noise_seed: 0,
            pending_phase: false,
            totals: EventCounts::default(),
            sort_scratch: Vec::new(),
            bin_start: Vec::new(),
            sort_pairs: Vec::new(),
            merge_tasks: Vec::new(),
        })
    }

    /// Sensor width, px.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Sensor height, px.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &EsimConfig {
        &self.config
    }

    /// The seed it was built with.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// Time of the last sample, µs; `None` before the first reset.
    pub fn last_time_us(&self) -> Option<i64> {
        self.t_prev_us
    }

    /// Events emitted since construction, by mechanism.
    pub fn counts(&self) -> EventCounts {
        self.totals
    }

    /// All events emitted since construction.
    pub fn events_fired_total(&self) -> u64 {
        self.totals.total()
    }

    /// The ON and OFF thresholds drawn for pixel `(x, y)`; `None` outside
    /// the sensor.
    pub fn contrast_thresholds(&self, x: usize, y: usize) -> Option<(f32, f32)> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let (b, i) = self.locate(x, y)?;
        let p = self.bands.get(b)?.px.get(i)?;
        Some((p.c_on, p.c_off))
    }

    /// The current reference level of pixel `(x, y)`, log units; `None`
    /// outside the sensor or while a random-phase reset waits for its
    /// first `advance`.
    pub fn reference_level(&self, x: usize, y: usize) -> Option<f32> {
        if self.pending_phase || x >= self.width || y >= self.height {
            return None;
        }
        let (b, i) = self.locate(x, y)?;
        Some(self.bands.get(b)?.px.get(i)?.l_ref)
    }

    fn locate(&self, x: usize, y: usize) -> Option<(usize, usize)> {
        let band_rows = self.bands.first()?.rows;
        let b = y / band_rows;
        Some((b, (y - b * band_rows) * self.width + x))
    }

    /// The photoreceptor's log signal of `luminance` (no low-pass), written
    /// into `out` (resized): what the pixels compare with their references.
    pub fn log_intensity(
        &self,
        luminance: &Image<f32>,
        out: &mut Image<f32>,
    ) -> Result<(), EsimError> {
        self.check_frame(luminance)?;
        out.reset(self.width, self.height, 0.0);
        for y in 0..self.height {
            self.model.log_row(luminance.row(y), out.row_mut(y));
        }
        Ok(())
    }

    /// Largest per-pixel change of the log signal between the previous
    /// sample and `luminance` (no low-pass), log units. Adaptive samplers
    /// (ESIM) insert a sample when this exceeds a fraction of C.
    pub fn max_log_change(&self, luminance: &Image<f32>) -> Result<f32, EsimError> {
        self.check_frame(luminance)?;
        if self.t_prev_us.is_none() {
            return Err(EsimError::NotReset);
        }
        let mut max = 0.0f32;
        let mut row = vec![0.0f32; self.width];
        for band in &self.bands {
            for r in 0..band.rows {
                self.model.log_row(luminance.row(band.row0 + r), &mut row);
                let prevs = band.px.l_prev.get(band.row_range(r)).unwrap_or_default();
                for (&lp, &l) in prevs.iter().zip(&row) {
                    max = max.max((l - lp).abs());
                }
            }
        }
        Ok(max)
    }

    /// ESIM's adaptive sampling: advance from the last sample to
    /// `t_end_us`, asking `render(t_us, frame)` for samples, and halving the
    /// step (down to `min_step_us`) wherever it would change some pixel's
    /// log signal by more than `max_log_change` (ESIM uses a fraction of C,
    /// e.g. 0.5·C); after an accepted step the next one may double again.
    /// `frame` is the caller's scratch image. Returns the number of samples
    /// rendered (accepted or not). Render errors pass through; emulator
    /// errors convert with `From`.
    pub fn advance_adaptive<E: From<EsimError>>(
        &mut self,
        t_end_us: i64,
        max_log_change: f32,
        min_step_us: i64,
        frame: &mut Image<f32>,
        mut render: impl FnMut(i64, &mut Image<f32>) -> Result<(), E>,
        out: &mut EventBuffer,
    ) -> Result<usize, E> {
        let mut t = self.t_prev_us.ok_or(EsimError::NotReset)?;
        if t_end_us <= t {
            return Err(EsimError::NonIncreasingTime {
                previous_us: t,
                got_us: t_end_us,
            }
            .into());
        }
        let min_step = min_step_us.max(1);
        let mut step = t_end_us - t;
        let mut renders = 0;
        while t < t_end_us {
            let t_next = (t + step).min(t_end_us);
            render(t_next, frame)?;
            renders += 1;
            let dt = t_next - t;
            if dt > min_step && self.max_log_change(frame)? > max_log_change {
                step = (dt / 2).max(min_step);
                continue;
            }
            self.advance(frame, t_next, out)?;
            t = t_next;
            step = dt.saturating_mul(2);
        }
        Ok(renders)
    }

    fn check_frame(&self, lum: &Image<f32>) -> Result<(), EsimError> {
        if lum.width != self.width
            || lum.height != self.height
            || lum.data.len() != self.width * self.height
        {
            return Err(EsimError::FrameSize {
                expected_width: self.width,
                expected_height: self.height,
                width: lum.width,
                height: lum.height,
                len: lum.data.len(),
            });
        }
        // One branch-free pass; the position is looked up only on failure.
        if !lum.data.iter().fold(true, |ok, v| ok & v.is_finite())
            && let Some(i) = lum.data.iter().position(|v| !v.is_finite())
        {
            return Err(EsimError::NonFiniteLuminance {
                x: i % self.width,
                y: i / self.width,
                value: lum.data.get(i).copied().unwrap_or(f32::NAN),
            });
        }
        Ok(())
    }

    fn restart(
        &mut self,
        luminance: &Image<f32>,
        t_us: i64,
        phase_seed: Option<u64>,
        epoch: u64,
    ) -> Result<(), EsimError> {
        self.check_frame(luminance)?;
        let model = self.model;
        self.noise_seed = hash(self.seed, Stream::Shot, epoch, u64::MAX);
        let noise_seed = self.noise_seed;
        self.bands.par_iter_mut().for_each(|b| {
            b.reset(&model, luminance, phase_seed);
            b.reset_noise(noise_seed);
        });
        self.pending_phase = phase_seed.is_some();
        self.t_prev_us = Some(t_us);
        self.t_origin_us = t_us;
        Ok(())
    }

    /// Continuous mode start: every pixel's reference := its current log
    /// signal; noise clocks restart at `t_us`.
    pub fn reset(&mut self, luminance: &Image<f32>, t_us: i64) -> Result<(), EsimError> {
        self.restart(luminance, t_us, None, 0)
    }

    /// Window mode start: each pixel's reference is placed at a random
    /// phase, a fraction u ~ U[0, 1) of the way from its last event's level
    /// to the next threshold in the direction it moves over the next
    /// interval (`L − L_ref = u·C_on` if brightening, `−u·C_off` if
    /// darkening). That is the steady state of a pixel in monotone motion;
    /// drawing `L − L_ref` uniformly over the whole `(−C_off, C_on)` would
    /// halve the expected event count of every moving pixel. It is not
    /// exact where the signal reverses: hysteresis skips one crossing after
    /// each reversal, which this draw cannot know about, so a window started
    /// cold overcounts. A burn-in reduces the bias: call this at `t − T` and
    /// `advance` through a few frames up to `t`, discarding their events
    /// (`tests/modes.rs`). On rendered forest frames the bias is much larger
    /// (`tests/rendered.rs`): their low-contrast textures make a pixel's log
    /// signal swing back and forth by less than C over tens of ms, which a
    /// sensor's hysteresis swallows and a fresh phase cannot know about, so
    /// the burn-in must cover those swings. Carrying the state is cheaper
    /// and closer: keep one simulator across windows and `advance` it to
    /// each window's start in one coarse step (events discarded), then
    /// through the window. A fresh phase is a new draw of every pixel's
    /// hidden state, so its per-window frames agree with a continuous run's
    /// no better than two continuous runs from different (equally valid)
    /// phases agree with each other. `docs/design.md` §4 gives the measured
    /// biases and correlations.
    ///
    /// u comes from a counter-based hash of `(seed, window_index, pixel)`,
    /// and the noise clocks restart with draws keyed by `window_index`, so
    /// every window is reproducible on its own.
    pub fn reset_random_phase(
        &mut self,
        luminance: &Image<f32>,
        t_us: i64,
        window_index: u64,
    ) -> Result<(), EsimError> {
        let phase_seed = hash(self.seed, Stream::Phase, window_index, 1);
        self.restart(
            luminance,
            t_us,
            Some(phase_seed),
            window_index.wrapping_add(1),
        )
    }

    /// Append the events in `(t_prev, t_us]` to `out`, sorted by time (ties
    /// by pixel index `y·width + x`, then by the order within the pixel),
    /// each with its label, so `out.labels.len() == out.len()` afterwards
    /// (labels of events already in `out` without labels are filled in as
    /// `Signal`). Errors, before any state changes: a frame of another
    /// size, a non-finite luminance, `t_us` not after the previous sample
    /// or more than [`MAX_STEP_US`] after it, or no reset yet.
    pub fn advance(
        &mut self,
        luminance: &Image<f32>,
        t_us: i64,
        out: &mut EventBuffer,
    ) -> Result<(), EsimError> {
        let step = self.step_pixels(luminance, t_us)?;
        self.merge(&step, out);
        Ok(())
    }

    /// [`Self::advance`] without collecting the events: every pixel's state
    /// (references, refractory times, low-pass, noise streams) and the
    /// [`Self::counts`] move exactly as there, but the events are not
    /// sorted or written. For stretches whose events nobody reads, such as
    /// the gap between two closed-loop windows (sorting the events of a
    /// long interval costs more than finding them).
    pub fn advance_discarding(
        &mut self,
        luminance: &Image<f32>,
        t_us: i64,
    ) -> Result<(), EsimError> {
        self.step_pixels(luminance, t_us).map(|_| ())
    }

    /// Validate the sample and run every band's pixels from the previous
    /// sample to `t_us`; the events wait in the bands for [`Self::merge`].
    fn step_pixels(&mut self, luminance: &Image<f32>, t_us: i64) -> Result<Step, EsimError> {
        let t0 = self.t_prev_us.ok_or(EsimError::NotReset)?;
        self.check_frame(luminance)?;
        if t_us <= t0 {
            return Err(EsimError::NonIncreasingTime {
                previous_us: t0,
                got_us: t_us,
            });
        }
        let gap = t_us - t0;
        if gap > MAX_STEP_US {
            return Err(EsimError::TimeStepTooLarge {
                previous_us: t0,
                got_us: t_us,
                gap_us: gap,
                max_us: MAX_STEP_US,
            });
        }
        let dt_us = gap as u32;
        let bins = dt_us as usize + 1;
        let step = Step {
            t0_us: t0,
            dt_us,
            t0_rel_us: (t0 - self.t_origin_us) as f64,
            pending_phase: self.pending_phase,
            use_hist: bins.saturating_mul(self.bands.len())
                <= HIST_BUDGET + 4 * self.width * self.height,
            noise_seed: self.noise_seed,
        };
        let model = self.model;
        self.bands.par_iter_mut().for_each(|b| {
            b.counts = EventCounts::default();
            b.process(&model, luminance, &step);
        });
        self.pending_phase = false;
        self.t_prev_us = Some(t_us);
        for b in &self.bands {
            self.totals.add(&b.counts);
        }
        Ok(step)
    }

    /// Stable sort of the bands' events by time offset into `out`: a
    /// counting sort (the bands counted their events per µs) into one
    /// packed scratch array, which is then split into the output arrays
    /// in sequential passes (scattering into five arrays at once would
    /// keep five times as many cache lines in flight).
    fn merge(&mut self, step: &Step, out: &mut EventBuffer) {
        if out.labels.len() != out.len() {
            out.labels.resize(out.len(), EventLabel::Signal);
        }
        let n: usize = self.bands.iter().map(|b| b.raw.len).sum();
        let all_signal = !self.model.noise;
        if !step.use_hist {
            // Too many time bins for a counting sort (a long interval).
            self.merge_by_comparison(step.t0_us, all_signal, out);
            return;
        }
        let bins = step.dt_us as usize + 1;
        bin_cursors(&mut self.bands, bins, &mut self.bin_start);
        if self.sort_scratch.len() < n {
            self.sort_scratch.resize(n, 0);
        }
        let sorted = &mut self.sort_scratch[..n];
        let threads = rayon::current_num_threads().min(MERGE_THREADS_MAX);
        let parallel = threads > 1 && n > MERGE_PARALLEL_MIN_EVENTS;
        if parallel {
            plan_merge_tasks(
                &mut self.merge_tasks,
                &self.bands,
                &self.bin_start,
                n,
                threads,
            );
            scatter_tasks(&mut self.merge_tasks, sorted, &self.bands);
        } else {
            scatter_serial(&mut self.bands, sorted);
        }
        let sorted = &self.sort_scratch[..n];
        write_sorted(
            sorted,
            &self.bin_start,
            step.t0_us,
            all_signal,
            parallel,
            out,
        );
    }

    /// The merge for intervals too long for a counting sort: a stable
    /// comparison sort of `(time offset, event)` pairs.
    fn merge_by_comparison(&mut self, t0: i64, all_signal: bool, out: &mut EventBuffer) {
        let pairs = &mut self.sort_pairs;
        pairs.clear();
        for b in &self.bands {
            let row0_shifted = (b.row0 as u32) << 16;
            pairs.extend(
                b.raw
                    .events()
                    .iter()
                    .map(|e| (e.t_off(), sorted_event(e, row0_shifted))),
            );
        }
        // Stable: ties keep the pixel order of the concatenation.
        pairs.sort_by_key(|&(t, _)| t);
        out.t_us
            .extend(pairs.iter().map(|&(t, _)| t0 + i64::from(t)));
        self.sort_scratch.clear();
        self.sort_scratch.extend(pairs.iter().map(|&(_, e)| e));
        let EventBuffer {
            x, y, on, labels, ..
        } = out;
        extend_fields(&self.sort_scratch, x, y, on, labels, all_signal);
    }
}

/// The merge runs on at most this many threads (more add set-up, not speed).
const MERGE_THREADS_MAX: usize = 8;

/// Intervals with fewer events merge on one thread.
const MERGE_PARALLEL_MIN_EVENTS: usize = 1 << 17;

/// Turn the bands' per-bin counts into write cursors: exclusive prefix
/// sums, bin-major then band-major, give the start of each (bin, band)
/// run; `bin_start` gets the start of each bin (and the total) for the
/// timestamps.
fn bin_cursors(bands: &mut [Band], bins: usize, bin_start: &mut Vec<u32>) {
    bin_start.clear();
    let mut acc = 0u32;
    for bin in 0..bins {
        bin_start.push(acc);
        for b in bands.iter_mut() {
            if let Some(h) = b.hist.get_mut(bin) {
                let c = *h;
                *h = acc;
                acc += c;
            }
        }
    }
    bin_start.push(acc);
}

/// Split the `n` events' bins into `threads` tasks of about `n / threads`
/// events each; every task reads all events and writes its own range.
fn plan_merge_tasks(
    tasks: &mut Vec<MergeTask>,
    bands: &[Band],
    starts: &[u32],
    n: usize,
    threads: usize,
) {
    let bins = starts.len() - 1;
    tasks.resize_with(threads, MergeTask::default);
    let mut bin_lo = 0;
    for (j, task) in tasks.iter_mut().enumerate() {
        let bin_hi = if j + 1 == threads {
            bins
        } else {
            let target = (n * (j + 1) / threads) as u32;
            starts.partition_point(|&s| s < target).clamp(bin_lo, bins)
        };
        task.bin_lo = bin_lo;
        task.bin_hi = bin_hi;
        task.out_lo = starts.get(bin_lo).map_or(n, |&s| s as usize);
        task.cursors.clear();
        for b in bands {
            task.cursors
                .extend_from_slice(b.hist.get(bin_lo..bin_hi).unwrap_or(&[]));
        }
        bin_lo = bin_hi;
    }
}

/// Every band's events to its cursors' slots in `sorted`, on this thread.
fn scatter_serial(bands: &mut [Band], sorted: &mut [SortedEvent]) {
    for b in bands {
        let row0_shifted = (b.row0 as u32) << 16;
        for e in b.raw.events() {
            if let Some(slot) = b.hist.get_mut(e.t_off() as usize) {
                if let Some(dst) = sorted.get_mut(*slot as usize) {
                    *dst = sorted_event(e, row0_shifted);
                }
                *slot += 1;
            }
        }
    }
}

/// Append the time-sorted events to `out`: each bin's timestamp repeated
/// over its run (`starts`), and the coordinates, polarities and labels.
fn write_sorted(
    sorted: &[SortedEvent],
    starts: &[u32],
    t0: i64,
    all_signal: bool,
    parallel: bool,
    out: &mut EventBuffer,
) {
    let EventBuffer {
        t_us,
        x,
        y,
        on,
        labels,
    } = out;
    let times = |t_us: &mut Vec<i64>| {
        for (bin, run) in starts.windows(2).enumerate() {
            let count = run[1].saturating_sub(run[0]) as usize;
            t_us.extend(std::iter::repeat_n(t0 + bin as i64, count));
        }
    };
    if parallel {
        rayon::join(
            || times(t_us),
            || extend_fields(sorted, x, y, on, labels, all_signal),
        );
    } else {
        times(t_us);
        extend_fields(sorted, x, y, on, labels, all_signal);
    }
}

/// Keep only the events labelled [`EventLabel::Signal`] (a buffer without
/// labels is all signal and is left as it is); order is preserved.
pub fn retain_signal(events: &mut EventBuffer) {
    retain_signal_from(events, 0);
}

/// [`retain_signal`] on the events from index `start` on; those before it
/// stay as they are.
pub(crate) fn retain_signal_from(events: &mut EventBuffer, start: usize) {
    if events.labels.len() != events.len() {
        return;
    }
    let mut k = start;
    for i in start..events.len() {
        if events.labels[i] == EventLabel::Signal {
            events.t_us[k] = events.t_us[i];
            events.x[k] = events.x[i];
            events.y[k] = events.y[i];
            events.on[k] = events.on[i];
            events.labels[k] = EventLabel::Signal;
            k += 1;
        }
    }
    events.t_us.truncate(k);
    events.x.truncate(k);
    events.y.truncate(k);
    events.on.truncate(k);
    events.labels.truncate(k);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Where [`stays_inside`] holds, [`pixel_general`] without noise fires
    /// nothing and keeps the reference and the ready time, whatever the
    /// refractory state: the shortcut in [`Band::row_general`] is exact.
    /// Signals are drawn a few ulps either side of the thresholds, where
    /// the interpolation's rounding could matter.
    #[test]
    fn quiet_shortcut_matches_the_general_path() {
        let step = Step {
            t0_us: 10_000,
            dt_us: 1000,
            t0_rel_us: 5000.0,
            pending_phase: false,
            use_hist: false,
            noise_seed: 0,
        };
        let (mut inside, mut near) = (0, 0);
        for k in 0..400_000u64 {
            let u = |j: u64| unit(hash(7, Stream::Phase, k, j)) as f32;
            let (l_ref, c_on, c_off) = (4.0 * u(0) - 2.0, 0.1 + 0.3 * u(1), 0.1 + 0.3 * u(2));
            // Near a threshold within ±64 ulps, or anywhere in the band.
            let edge = |j: u64| {
                let t = if u(j) < 0.5 {
                    l_ref + c_on
                } else {
                    l_ref - c_off
                };
                let ulps = (u(j + 1) * 128.0) as i32 - 64;
                f32::from_bits((t.to_bits() as i32 + ulps) as u32)
            };
            let anywhere = |j: u64| l_ref - c_off + (c_on + c_off) * u(j);
            let l0 = if k % 3 == 0 { edge(3) } else { anywhere(3) };
            let l1 = if k % 3 == 1 { edge(5) } else { anywhere(5) };
            let ready = step.t0_us + (1500.0 * u(7)) as i64 - 400;
            let mut p = Pixel {
                l_ref,
                l_prev: l0,
                c_on,
                c_off,
            };
            if !stays_inside(l_ref, c_on, c_off, l0, l1) {
                continue;
            }
            inside += 1;
            near += usize::from(k % 3 != 2);
            let (mut raw, mut counts) = (RawBuf::default(), EventCounts::default());
            let got = pixel_general(&mut p, l1, ready, 200, &[], &step, 0, &mut raw, &mut counts);
            assert_eq!(
                (raw.len, got, p.l_ref, p.l_prev),
                (0, ready, l_ref, l1),
                "case {k}"
            );
        }
        assert!(inside > 100_000 && near > 10_000, "{inside} {near}");
    }

    /// The low-pass's α is exactly 1 in f32 wherever the row shortcut
    /// skips `exp_m1`.
    #[test]
    fn settled_low_pass_is_exactly_one() {
        for k in 0..100_000 {
            let x = 18.0 + f64::from(k) * 1e-3;
            assert_eq!(-(-x).exp_m1() as f32, 1.0, "{x}");
        }
        // And the row shortcut gives what the per-pixel formula gives.
        let input: Vec<f32> = (0..64).map(|i| i as f32 / 40.0).collect();
        let prevs: Vec<f32> = (0..64).map(|i| (i as f32 * 0.37).sin()).collect();
        let target: Vec<f32> = (0..64).map(|i| (i as f32 * 0.11).cos()).collect();
        for dt_us in [1000.0, 30_000.0, 49_000.0] {
            let lowpass = (std::f64::consts::TAU * 1500.0 * 1e-6, 20.0 / 255.0);
            let mut got = target.clone();
            lowpass_row(lowpass, dt_us, &input, &prevs, &mut got);
            for (j, ((&g, &lp), &l)) in got.iter().zip(&prevs).zip(&target).enumerate() {
                let fc = lowpass.0 * (f64::from(input[j]) + lowpass.1) / (1.0 + lowpass.1);
                let alpha = -(-dt_us * fc).exp_m1() as f32;
                assert_eq!(g, lp + alpha * (l - lp), "dt {dt_us} pixel {j}");
            }
        }
    }

    #[test]
    fn retain_signal_keeps_order() {
        use blurnav_core::Event;
        let mut b = EventBuffer::new();
        for (i, l) in [
            EventLabel::Shot,
            EventLabel::Signal,
            EventLabel::Hot,
            EventLabel::Signal,
        ]
        .into_iter()
        .enumerate()
        {
            b.push_labeled(
                Event {
                    t_us: i as i64,
                    x: i as u16,
                    y: 0,
                    on: true,
                },
                l,
            );
        }
        retain_signal(&mut b);
        assert_eq!(b.t_us, vec![1, 3]);
        assert_eq!(b.labels.len(), 2);
    }

    #[test]
    fn fast_ln_matches_std() {
        let mut worst = 0.0f64;
        let mut x = 1e-4f32;
        while x < 1e4 {
            let got = fast_ln(x) as f64;
            let want = (x as f64).ln();
            // A couple of f32 ulps of the result.
            worst = worst.max((got - want).abs() / (1.0 + want.abs()));
            x *= 1.0007;
        }
        assert!(worst < 2.5e-7, "worst relative error {worst}");
    }

    #[test]
    fn lin_log_is_continuous_and_increasing() {
        let c = EsimConfig {
            photoreceptor: Photoreceptor::LinLog,
            ..EsimConfig::default()
        };
        let m = Model::new(&c);
        let t = m.lin_log_t;
        let below = m.log_one(t * (1.0 - 1e-4));
        let above = m.log_one(t * (1.0 + 1e-4));
        assert!((above - below).abs() < 1e-3);
        let mut prev = m.log_one(0.0);
        for k in 1..1000 {
            let v = m.log_one(k as f32 * 1e-3);
            assert!(v > prev, "not increasing at {k}");
            prev = v;
        }
        assert!((m.log_one(0.5) - 0.5f32.ln()).abs() < 1e-6);
    }
}
