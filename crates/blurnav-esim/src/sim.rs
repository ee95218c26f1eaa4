//! The pixel model and its driver, [`EventSimulator`].
//!
//! Layout: the sensor is split into bands of rows. Each band owns its
//! pixels' state and a scratch list of the events it produced in the
//! current interval, in pixel order, plus a histogram of their integer
//! time offsets. Bands run in parallel (rayon); the merge is a stable
//! counting sort by time offset that visits bands in row order, so the
//! output order — time, then pixel index `y·width + x`, then the order of
//! the events within the pixel — does not depend on the thread count.

use blurnav_core::{EventBuffer, EventLabel, Image};
use rayon::prelude::*;

use crate::config::{EsimConfig, Photoreceptor};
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
/// ulps. Written out (instead of `f32::ln`, a libm call) so the per-row
/// loop vectorises: the photoreceptor is a third of the emulator's time.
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

/// The state the signal path needs per pixel, kept together (16 bytes)
/// because the inner loop reads all of it.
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

/// An event as the bands produce it, before the merge.
#[derive(Debug, Clone, Copy)]
struct RawEvent {
    /// Time after the interval start, µs, in `[1, Δt]`.
    t_off: u32,
    /// `x | y << 16`.
    xy: u32,
    /// Bit 0: polarity (1 = ON); bits 1–2: the label.
    meta: u8,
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
    pixels: Vec<Pixel>,
    /// Earliest time each pixel may fire again, µs (absolute); only kept
    /// when the refractory period is on.
    ready_us: Vec<i64>,
    /// Empty when noise is off.
    noise: Vec<NoisePixel>,
    /// `noise[i].next_any_us`, kept apart so the per-pixel check reads 8
    /// bytes instead of a 64-byte record.
    noise_next_us: Vec<f64>,
    log_row: Vec<f32>,
    raw: Vec<RawEvent>,
    hist: Vec<u32>,
    noise_events: Vec<NoiseEvent>,
    counts: EventCounts,
}

#[inline(always)]
fn time_offset(t_rel: f64, dt_us: u32) -> u32 {
    // The event is stamped at the first µs tick at or after the crossing;
    // NaN or out-of-range values (degenerate slopes) are clamped into the
    // interval `(t0, t1]`. `ceil` by hand: without SSE4.1 `f64::ceil` is a
    // libm call, a tenth of the emulator's time.
    let t = t_rel as u32; // truncates; saturates; NaN → 0
    let t = t.saturating_add(u32::from(f64::from(t) < t_rel));
    t.clamp(1, dt_us)
}

#[inline(always)]
fn meta(on: bool, label: EventLabel) -> u8 {
    on as u8 | ((label as u8) << 1)
}

fn label_from_meta(m: u8) -> EventLabel {
    match m >> 1 {
        0 => EventLabel::Signal,
        1 => EventLabel::Shot,
        2 => EventLabel::Leak,
        _ => EventLabel::Hot,
    }
}

impl Band {
    fn row_pixels(&mut self, r: usize) -> &mut [Pixel] {
        let w = self.width;
        &mut self.pixels[r * w..(r + 1) * w]
    }

    /// Set every pixel's level from `lum`; `phase` = Some(seed) stores a
    /// random phase for the next `advance` to turn into a reference.
    fn reset(&mut self, model: &Model, lum: &Image<f32>, phase_seed: Option<u64>) {
        let w = self.width;
        for r in 0..self.rows {
            let y = self.row0 + r;
            let mut log_row = std::mem::take(&mut self.log_row);
            model.log_row(lum.row(y), &mut log_row);
            for (x, (p, &l)) in self.row_pixels(r).iter_mut().zip(&log_row).enumerate() {
                p.l_prev = l;
                p.l_ref = match phase_seed {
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
            if let Some((two_pi_f, dark)) = model.lowpass {
                let px = &self.pixels[r * w..(r + 1) * w];
                for ((l, p), &i) in log_row.iter_mut().zip(px).zip(input) {
                    let fc = two_pi_f * (f64::from(i.max(0.0)) + dark) / (1.0 + dark);
                    let alpha = -(-dt_f * fc).exp_m1() as f32;
                    *l = p.l_prev + alpha * (*l - p.l_prev);
                }
            }
            if step.pending_phase {
                for (p, &l1) in self.pixels[r * w..(r + 1) * w].iter_mut().zip(&log_row) {
                    let u = p.l_ref;
                    // The phase is the fraction of the way to the threshold
                    // in the direction the pixel is moving: the steady state
                    // of a pixel under monotone motion.
                    p.l_ref = if l1 >= p.l_prev {
                        p.l_prev - u * p.c_on
                    } else {
                        p.l_prev + u * p.c_off
                    };
                }
            }
            if fast {
                self.row_fast(r, &log_row, step);
            } else {
                self.row_general(model, r, &log_row, step);
            }
        }
        self.log_row = log_row;
    }

    /// No refractory period, no noise: the common case, kept tight (and out
    /// of line, so its registers are not shared with the caller's loop).
    #[inline(never)]
    fn row_fast(&mut self, r: usize, log_row: &[f32], step: &Step) {
        let w = self.width;
        let y = (self.row0 + r) as u32;
        let (raw, hist) = (&mut self.raw, &mut self.hist);
        let mut fired = 0u64;
        for (x, (p, &l1)) in self.pixels[r * w..(r + 1) * w]
            .iter_mut()
            .zip(log_row)
            .enumerate()
        {
            fired += pixel_fast(p, l1, x as u32 | (y << 16), step.dt_us, raw, hist);
        }
        self.counts.signal += fired;
    }

    /// Refractory period and/or noise on.
    fn row_general(&mut self, model: &Model, r: usize, log_row: &[f32], step: &Step) {
        let w = self.width;
        let y = self.row0 + r;
        let t1_rel = step.t0_rel_us + f64::from(step.dt_us);
        for (x, &l1) in log_row.iter().enumerate() {
            let i = r * w + x;
            self.noise_events.clear();
            if let Some(next) = self.noise_next_us.get_mut(i)
                && *next <= t1_rel
                && let Some(n) = self.noise.get_mut(i)
            {
                gather_noise(n, (y * w + x) as u64, step, t1_rel, &mut self.noise_events);
                *next = n.next_any_us;
            }
            let xy = x as u32 | ((y as u32) << 16);
            let ready = self.ready_us.get(i).copied().unwrap_or(i64::MIN);
            let Some(p) = self.pixels.get_mut(i) else {
                continue;
            };
            if model.refractory_us == 0 && self.noise_events.is_empty() {
                self.counts.signal +=
                    pixel_fast(p, l1, xy, step.dt_us, &mut self.raw, &mut self.hist);
                continue;
            }
            let ready = pixel_general(
                p,
                l1,
                ready,
                model.refractory_us,
                &self.noise_events,
                step,
                xy,
                &mut self.raw,
                &mut self.hist,
                &mut self.counts,
            );
            if let Some(rd) = self.ready_us.get_mut(i) {
                *rd = ready;
            }
        }
    }
}

/// One pixel over one interval without refractory period or noise events:
/// every crossing of `L_ref + k·C_on` (or `− k·C_off`) between the previous
/// sample and `l1`, at its linearly interpolated time. Returns the count.
#[inline(always)]
fn pixel_fast(
    p: &mut Pixel,
    l1: f32,
    xy: u32,
    dt_us: u32,
    raw: &mut Vec<RawEvent>,
    hist: &mut [u32],
) -> u64 {
    let l0 = p.l_prev;
    p.l_prev = l1;
    let (c, meta, up) = if p.l_ref + p.c_on <= l1 {
        (p.c_on, 1u8, true)
    } else if p.l_ref - p.c_off >= l1 {
        (-p.c_off, 0u8, false)
    } else {
        return 0;
    };
    // Crossing k (from 1) is at level L_ref + k·c, time
    // (L_ref + k·c − l0)·Δt/(l1 − l0): an arithmetic progression in time.
    let inv = f64::from(dt_us) / f64::from(l1 - l0);
    let mut level = p.l_ref + c;
    let mut t = f64::from(level - l0) * inv;
    let t_step = f64::from(c) * inv;
    let mut fired = 0;
    loop {
        let t_off = time_offset(t, dt_us);
        raw.push(RawEvent { t_off, xy, meta });
        if let Some(h) = hist.get_mut(t_off as usize) {
            *h += 1;
        }
        fired += 1;
        p.l_ref = level;
        level += c;
        t += t_step;
        if (up && level > l1) || (!up && level < l1) {
            break;
        }
    }
    fired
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
    while n.next_leak_us <= t1_rel {
        out.push(NoiseEvent {
            t_rel_us: n.next_leak_us - t0,
            label: EventLabel::Leak,
            on: true,
        });
        n.next_leak_us += n.leak_period_us;
    }
    while n.next_hot_us <= t1_rel {
        out.push(NoiseEvent {
            t_rel_us: n.next_hot_us - t0,
            label: EventLabel::Hot,
            on: true,
        });
        n.next_hot_us += n.hot_period_us;
    }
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
    xy: u32,
    raw: &mut Vec<RawEvent>,
    hist: &mut [u32],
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
        raw.push(RawEvent {
            t_off,
            xy,
            meta: meta(on, label),
        });
        if let Some(h) = hist.get_mut(t_off as usize) {
            *h += 1;
        }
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
    sort_scratch: Vec<RawEvent>,
    merge_tasks: Vec<MergeTask>,
}

/// One thread's share of the parallel merge: the bins `[bin_lo, bin_hi)`,
/// which land in `[out_lo, out_hi)` of the time-sorted scratch.
#[derive(Debug, Clone, Default)]
struct MergeTask {
    bin_lo: usize,
    bin_hi: usize,
    out_lo: usize,
    /// Write cursors, band-major: `bands × (bin_hi − bin_lo)`.
    cursors: Vec<u32>,
}

impl MergeTask {
    fn scatter(&mut self, out: &mut [RawEvent], bands: &[Band]) {
        let nb = self.bin_hi - self.bin_lo;
        for (k, band) in bands.iter().enumerate() {
            let Some(cur) = self.cursors.get_mut(k * nb..(k + 1) * nb) else {
                continue;
            };
            for e in &band.raw {
                let b = (e.t_off as usize).wrapping_sub(self.bin_lo);
                if let Some(c) = cur.get_mut(b) {
                    if let Some(dst) = out.get_mut((*c as usize).wrapping_sub(self.out_lo)) {
                        *dst = *e;
                    }
                    *c += 1;
                }
            }
        }
    }
}

/// Run the merge tasks in parallel on disjoint parts of `out` (recursive
/// halving with `rayon::join`: no allocation).
fn scatter_tasks(tasks: &mut [MergeTask], out: &mut [RawEvent], bands: &[Band]) {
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

/// Split time-sorted packed events into the SoA output slices, in parallel
/// halves down to 64 k events.
fn fill_soa(
    src: &[RawEvent],
    t0_us: i64,
    t: &mut [i64],
    x: &mut [u16],
    y: &mut [u16],
    on: &mut [bool],
    labels: &mut [EventLabel],
) {
    if src.len() > 1 << 16 {
        let m = src.len() / 2;
        let (sa, sb) = src.split_at(m);
        let (ta, tb) = t.split_at_mut(m.min(t.len()));
        let (xa, xb) = x.split_at_mut(m.min(x.len()));
        let (ya, yb) = y.split_at_mut(m.min(y.len()));
        let (oa, ob) = on.split_at_mut(m.min(on.len()));
        let (la, lb) = labels.split_at_mut(m.min(labels.len()));
        rayon::join(
            || fill_soa(sa, t0_us, ta, xa, ya, oa, la),
            || fill_soa(sb, t0_us, tb, xb, yb, ob, lb),
        );
        return;
    }
    for (e, d) in src.iter().zip(t) {
        *d = t0_us + i64::from(e.t_off);
    }
    for (e, d) in src.iter().zip(x) {
        *d = e.xy as u16;
    }
    for (e, d) in src.iter().zip(y) {
        *d = (e.xy >> 16) as u16;
    }
    for (e, d) in src.iter().zip(on) {
        *d = e.meta & 1 == 1;
    }
    for (e, d) in src.iter().zip(labels) {
        *d = label_from_meta(e.meta);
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
        let nz = &config.noise;
        while row0 < height {
            let rows = band_rows.min(height - row0);
            let n = rows * width;
            let mut pixels = Vec::with_capacity(n);
            let mut noise = Vec::new();
            for i in 0..n {
                let pix = (row0 * width + i) as u64;
                let draw = |stream_a, stream_b, nominal: f64| {
                    let z = normal(hash(seed, stream_a, pix, 0), hash(seed, stream_b, pix, 0));
                    (nominal + config.threshold_sigma * z).max(config.threshold_floor) as f32
                };
                pixels.push(Pixel {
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
                });
                if model.noise {
                    let s = nz.rate_spread_log;
                    let spread = |stream_a, stream_b| {
                        let z = normal(hash(seed, stream_a, pix, 1), hash(seed, stream_b, pix, 1));
                        (s * z - 0.5 * s * s).exp()
                    };
                    let shot_hz = nz.shot_rate_hz * spread(Stream::ShotRate, Stream::LeakRate);
                    let leak_hz = nz.leak_rate_hz * spread(Stream::LeakRate, Stream::ShotRate);
                    let hot = unit(hash(seed, Stream::Hot, pix, 0)) < nz.hot_pixel_fraction;
                    noise.push(NoisePixel {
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
                    });
                }
            }
            bands.push(Band {
                row0,
                rows,
                width,
                pixels,
                ready_us: if model.refractory_us > 0 {
                    vec![i64::MIN; n]
                } else {
                    Vec::new()
                },
                noise_next_us: vec![f64::INFINITY; noise.len()],
                noise,
                log_row: vec![0.0; width],
                raw: Vec::new(),
                hist: Vec::new(),
                noise_events: Vec::new(),
                counts: EventCounts::default(),
            });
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
        let p = self.bands.get(b)?.pixels.get(i)?;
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
        Some(self.bands.get(b)?.pixels.get(i)?.l_ref)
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
                let px = &band.pixels[r * self.width..(r + 1) * self.width];
                for (p, &l) in px.iter().zip(&row) {
                    max = max.max((l - p.l_prev).abs());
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
    /// cold overcounts (+18 % on the translating test texture at
    /// 0.37 px/ms). A burn-in reduces the bias: call this at `t − T` and
    /// `advance` through a few frames up to `t`, discarding their events
    /// (T = 8 ms: +1 % with eight 1 ms frames, +7 % with one frame; see
    /// `tests/modes.rs`). On rendered forest frames the bias is much larger
    /// (about +140 % cold, +105 % with that burn-in, `tests/rendered.rs`):
    /// their log signal wanders back and forth by less than C, which a
    /// sensor's hysteresis swallows and a fresh phase cannot know about.
    /// There, carry the state instead: keep one simulator across windows
    /// and `advance` it to each window's start in one coarse step (events
    /// discarded), then through the window: +1 % with 20 ms gaps.
    /// u comes from
    /// a counter-based hash of `(seed, window_index, pixel)`, and the noise
    /// clocks restart with draws keyed by `window_index`, so every window
    /// is reproducible on its own.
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
        self.merge(&step, out);
        Ok(())
    }

    /// Stable sort of the bands' events by time offset into `out`.
    fn merge(&mut self, step: &Step, out: &mut EventBuffer) {
        if out.labels.len() != out.len() {
            out.labels.resize(out.len(), EventLabel::Signal);
        }
        let n: usize = self.bands.iter().map(|b| b.raw.len()).sum();
        // Scatter the packed events into time order first (one stream per
        // time bin, 12 bytes each), then split them into the SoA output in
        // sequential passes: much kinder to the caches than scattering into
        // five arrays at once.
        let threads = rayon::current_num_threads().min(8);
        let parallel = threads > 1 && n > 1 << 17;
        let sorted = &mut self.sort_scratch;
        if step.use_hist {
            if sorted.len() < n {
                sorted.resize(
                    n,
                    RawEvent {
                        t_off: 0,
                        xy: 0,
                        meta: 0,
                    },
                );
            }
            // Exclusive prefix sums, bin-major then band-major: the start of
            // each (bin, band) run.
            let mut acc = 0u32;
            let bins = step.dt_us as usize + 1;
            for bin in 0..bins {
                for b in &mut self.bands {
                    if let Some(h) = b.hist.get_mut(bin) {
                        let c = *h;
                        *h = acc;
                        acc += c;
                    }
                }
            }
            if parallel {
                // Bin ranges of about n / threads events each; every task
                // reads all events and writes its own range.
                let starts = self.bands.first().map(|b| b.hist.as_slice()).unwrap_or(&[]);
                self.merge_tasks.resize_with(threads, MergeTask::default);
                let mut bin_lo = 0;
                for (j, task) in self.merge_tasks.iter_mut().enumerate() {
                    let bin_hi = if j + 1 == threads {
                        bins
                    } else {
                        let target = (n * (j + 1) / threads) as u32;
                        starts.partition_point(|&s| s < target).max(bin_lo)
                    };
                    task.bin_lo = bin_lo;
                    task.bin_hi = bin_hi;
                    task.out_lo = starts.get(bin_lo).map_or(n, |&s| s as usize);
                    task.cursors.clear();
                    for b in &self.bands {
                        task.cursors
                            .extend_from_slice(b.hist.get(bin_lo..bin_hi).unwrap_or(&[]));
                    }
                    bin_lo = bin_hi;
                }
                scatter_tasks(&mut self.merge_tasks, &mut sorted[..n], &self.bands);
            } else {
                for b in &mut self.bands {
                    for e in &b.raw {
                        if let Some(slot) = b.hist.get_mut(e.t_off as usize) {
                            if let Some(dst) = sorted.get_mut(*slot as usize) {
                                *dst = *e;
                            }
                            *slot += 1;
                        }
                    }
                }
            }
        } else {
            sorted.clear();
            for b in &self.bands {
                sorted.extend_from_slice(&b.raw);
            }
            // Stable: ties keep the pixel order of the concatenation.
            sorted.sort_by_key(|e| e.t_off);
        }
        if parallel {
            let base = out.len();
            let total = base + n;
            out.t_us.resize(total, 0);
            out.x.resize(total, 0);
            out.y.resize(total, 0);
            out.on.resize(total, false);
            out.labels.resize(total, EventLabel::Signal);
            fill_soa(
                &sorted[..n],
                step.t0_us,
                &mut out.t_us[base..],
                &mut out.x[base..],
                &mut out.y[base..],
                &mut out.on[base..],
                &mut out.labels[base..],
            );
            return;
        }
        let sorted = &sorted[..n.min(sorted.len())];
        let t0 = step.t0_us;
        out.t_us
            .extend(sorted.iter().map(|e| t0 + i64::from(e.t_off)));
        out.x.extend(sorted.iter().map(|e| e.xy as u16));
        out.y.extend(sorted.iter().map(|e| (e.xy >> 16) as u16));
        out.on.extend(sorted.iter().map(|e| e.meta & 1 == 1));
        out.labels
            .extend(sorted.iter().map(|e| label_from_meta(e.meta)));
    }
}

/// Keep only the events labelled [`EventLabel::Signal`] (a buffer without
/// labels is all signal and is left as it is); order is preserved.
pub fn retain_signal(events: &mut EventBuffer) {
    if events.labels.len() != events.len() {
        return;
    }
    let mut k = 0;
    for i in 0..events.len() {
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
