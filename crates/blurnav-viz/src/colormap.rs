//! Colour maps and the image → colour conversions built on them.
//!
//! The perceptually uniform maps (viridis, inferno, magma, cividis) are the
//! published 256-entry matplotlib tables as shipped by `colorous` (a port of
//! d3-scale-chromatic); turbo is Google's Turbo as published in d3. They are
//! sampled once into a 256-entry lookup table, so mapping an image costs a
//! multiply and an index per pixel.

use blurnav_core::{EventSlice, Image};

use crate::rgb::{Rgb, RgbImage};

/// A colour map from a scalar in [0, 1] to sRGB.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Colormap {
    /// Black → purple → orange → pale yellow; perceptually uniform, the
    /// default for sharpness (dark = blurred/free, bright = sharp/near).
    #[default]
    Inferno,
    /// Dark blue → green → yellow; perceptually uniform.
    Viridis,
    /// Black → purple → peach → near white; perceptually uniform.
    Magma,
    /// Blue → grey → yellow; perceptually uniform and colour-vision-deficiency friendly.
    Cividis,
    /// Google's Turbo: an improved rainbow, for depth where hue aids reading values.
    Turbo,
    /// Linear grey ramp in sRGB code values, black → white.
    Grey,
}

/// Colour given to NaN pixels by [`apply_colormap`] (mid grey).
pub const NAN_COLOUR: Rgb = [110, 110, 110];

impl Colormap {
    /// Every map, for pickers and tests.
    pub const ALL: [Colormap; 6] = [
        Colormap::Inferno,
        Colormap::Viridis,
        Colormap::Magma,
        Colormap::Cividis,
        Colormap::Turbo,
        Colormap::Grey,
    ];

    /// The map's lower-case name (as in matplotlib).
    pub fn name(self) -> &'static str {
        match self {
            Colormap::Inferno => "inferno",
            Colormap::Viridis => "viridis",
            Colormap::Magma => "magma",
            Colormap::Cividis => "cividis",
            Colormap::Turbo => "turbo",
            Colormap::Grey => "grey",
        }
    }

    /// Colour at `t` ∈ [0, 1] (clamped; NaN gives [`NAN_COLOUR`]).
    pub fn rgb(self, t: f32) -> Rgb {
        if t.is_nan() {
            return NAN_COLOUR;
        }
        let t = f64::from(t.clamp(0.0, 1.0));
        let g = match self {
            Colormap::Inferno => colorous::INFERNO,
            Colormap::Viridis => colorous::VIRIDIS,
            Colormap::Magma => colorous::MAGMA,
            Colormap::Cividis => colorous::CIVIDIS,
            Colormap::Turbo => colorous::TURBO,
            Colormap::Grey => {
                let v = (t * 255.0).round() as u8;
                return [v, v, v];
            }
        };
        let c = g.eval_continuous(t);
        [c.r, c.g, c.b]
    }

    /// The map sampled at 256 evenly spaced points, 0 and 1 included.
    pub fn lut(self) -> [Rgb; 256] {
        let mut lut = [[0u8; 3]; 256];
        for (i, c) in lut.iter_mut().enumerate() {
            *c = self.rgb(i as f32 / 255.0);
        }
        lut
    }
}

/// Smallest and largest finite value, `None` if there is none.
pub fn value_range(image: &Image<f32>) -> Option<(f32, f32)> {
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for &v in image.data.iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// The `lo_q` and `hi_q` quantiles (0–1) of the finite values, `None` if
/// there is none. A robust display range: one hot pixel cannot wash the
/// picture out (e.g. `percentile_range(&f, 0.0, 0.995)` for sharpness).
pub fn percentile_range(image: &Image<f32>, lo_q: f32, hi_q: f32) -> Option<(f32, f32)> {
    let mut v: Vec<f32> = image
        .data
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if v.is_empty() {
        return None;
    }
    let pick = |v: &mut Vec<f32>, q: f32| {
        let k = ((q.clamp(0.0, 1.0) * (v.len() - 1) as f32).round() as usize).min(v.len() - 1);
        *v.select_nth_unstable_by(k, f32::total_cmp).1
    };
    let lo = pick(&mut v, lo_q.min(hi_q));
    let hi = pick(&mut v, hi_q.max(lo_q));
    Some((lo, hi))
}

/// Map `image` through `colormap`: `range = Some((lo, hi))` maps lo → 0 and
/// hi → 1 (values outside are clamped); `None` uses [`value_range`]. A
/// constant image maps to the bottom colour; NaN to [`NAN_COLOUR`]; +∞/−∞
/// to the top/bottom colour.
pub fn apply_colormap(
    image: &Image<f32>,
    colormap: Colormap,
    range: Option<(f32, f32)>,
) -> RgbImage {
    let mut out = RgbImage::default();
    apply_colormap_into(image, colormap, range, &mut out);
    out
}

/// [`apply_colormap`] into a caller-owned image (resized, allocation reused).
pub fn apply_colormap_into(
    image: &Image<f32>,
    colormap: Colormap,
    range: Option<(f32, f32)>,
    out: &mut RgbImage,
) {
    let lut = colormap.lut();
    let (lo, hi) = range.or_else(|| value_range(image)).unwrap_or((0.0, 1.0));
    let scale = if hi > lo { 255.0 / (hi - lo) } else { 0.0 };
    out.width = image.width;
    out.height = image.height;
    out.data.clear();
    out.data.resize(3 * image.data.len(), 0);
    for (px, &v) in out.data.chunks_exact_mut(3).zip(&image.data) {
        let c = if v.is_nan() {
            NAN_COLOUR
        } else {
            // Clamp in index space; `as usize` saturates so ±∞ is safe too.
            let i = ((v - lo) * scale + 0.5).clamp(0.0, 255.0) as usize;
            lut[i.min(255)]
        };
        px.copy_from_slice(&c);
    }
}

/// The sRGB transfer function (IEC 61966-2-1) from linear [0, 1] to 8 bits.
pub fn linear_to_srgb8(v: f32) -> u8 {
    let v = if v.is_nan() { 0.0 } else { v.clamp(0.0, 1.0) };
    let s = if v <= 0.003_130_8 {
        12.92 * v
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round().clamp(0.0, 255.0) as u8
}

/// Tone-map linear luminance to grey sRGB.
///
/// Exposure rule: the 99th percentile of the finite, non-negative
/// luminance becomes white (1.0), so specular outliers clip but the scene
/// keeps its contrast whatever the renderer's absolute units; values above
/// clip, negatives and NaN are black; then the sRGB transfer function. An
/// all-dark image stays black. Use [`tone_map_luminance_white`] for a fixed
/// exposure across frames (e.g. a video).
pub fn tone_map_luminance(luminance: &Image<f32>) -> RgbImage {
    let finite = Image {
        width: luminance.width,
        height: luminance.height,
        data: luminance
            .data
            .iter()
            .map(|&v| {
                if v.is_finite() && v >= 0.0 {
                    v
                } else {
                    f32::NAN
                }
            })
            .collect(),
    };
    let white = percentile_range(&finite, 0.0, 0.99).map_or(0.0, |r| r.1);
    tone_map_luminance_white(luminance, white)
}

/// Tone-map with a given white level: `white` (linear units) → 1.0, then
/// sRGB. `white ≤ 0` or non-finite gives a black image.
pub fn tone_map_luminance_white(luminance: &Image<f32>, white: f32) -> RgbImage {
    let gain = if white.is_finite() && white > 0.0 {
        1.0 / white
    } else {
        0.0
    };
    let mut data = Vec::with_capacity(3 * luminance.data.len());
    for &v in &luminance.data {
        let g = linear_to_srgb8(v * gain);
        data.extend_from_slice(&[g, g, g]);
    }
    RgbImage {
        width: luminance.width,
        height: luminance.height,
        data,
    }
}

/// Brightness of an event pixel with `count` events, on a log scale from
/// 0.6 (one event) to 1.0 (`saturate` events or more): a single event is
/// clearly visible on black, and busy pixels stand out without a hot pixel
/// flattening everything else.
fn event_brightness(count: u32, saturate: u32) -> f32 {
    if count == 0 {
        return 0.0;
    }
    if saturate <= 1 {
        return 1.0;
    }
    let t = ((count as f32).ln() / (saturate as f32).ln()).clamp(0.0, 1.0);
    0.6 + 0.4 * t
}

/// The 99th percentile of the non-zero counts (at least 2, at most 255),
/// where the brightness of an event pixel saturates; from a histogram, so
/// no allocation.
fn saturation_count(counts: impl Iterator<Item = u32>) -> u32 {
    let mut hist = [0u32; 256];
    let mut n = 0u64;
    for c in counts.filter(|&c| c > 0) {
        hist[c.min(255) as usize] += 1;
        n += 1;
    }
    if n == 0 {
        return 2;
    }
    let want = (n as f64 * 0.99).ceil() as u64;
    let mut seen = 0u64;
    for (c, &k) in hist.iter().enumerate() {
        seen += u64::from(k);
        if seen >= want {
            return (c as u32).max(2);
        }
    }
    255
}

/// Slightly warm white scaled by the count's brightness: reads as "light"
/// on black without glare.
fn event_colour(count: u32, saturate: u32) -> Rgb {
    let b = event_brightness(count, saturate);
    [
        (255.0 * b).round() as u8,
        (246.0 * b).round() as u8,
        (224.0 * b).round() as u8,
    ]
}

/// An event-count frame as a picture: black where nothing fired, white-hot
/// where events fired, brighter with more events (log scale, saturating at
/// the 99th percentile of the non-zero counts).
pub fn event_frame_to_rgb(counts: &Image<u16>) -> RgbImage {
    let mut out = RgbImage::default();
    event_frame_to_rgb_into(counts, &mut out);
    out
}

/// [`event_frame_to_rgb`] into a caller-owned image.
pub fn event_frame_to_rgb_into(counts: &Image<u16>, out: &mut RgbImage) {
    let sat = saturation_count(counts.data.iter().map(|&c| u32::from(c)));
    out.width = counts.width;
    out.height = counts.height;
    out.data.clear();
    out.data.resize(3 * counts.data.len(), 0);
    // Most pixels are 0 (black, already written); the few counts in use
    // get their colour from a small table.
    let mut table = [[0u8; 3]; 64];
    for (c, t) in table.iter_mut().enumerate() {
        *t = event_colour(c as u32, sat);
    }
    for (px, &c) in out.data.chunks_exact_mut(3).zip(&counts.data) {
        if c != 0 {
            let col = table
                .get(usize::from(c))
                .copied()
                .unwrap_or_else(|| event_colour(u32::from(c), sat));
            px.copy_from_slice(&col);
        }
    }
}

/// Colour of pixels where only ON events fired (sky blue).
pub const ON_COLOUR: Rgb = [86, 180, 233];
/// Colour of pixels where only OFF events fired (orange).
pub const OFF_COLOUR: Rgb = [240, 150, 40];

/// Events drawn by polarity on black, `width × height`: ON blue, OFF
/// orange (Okabe–Ito, safe for colour-vision deficiency), pixels with both
/// a mix leaning to the majority; brightness grows with the count as in
/// [`event_frame_to_rgb`]. Events outside the image are skipped. Returns
/// the picture and the number of events drawn.
pub fn events_to_rgb(events: &EventSlice<'_>, width: usize, height: usize) -> (RgbImage, usize) {
    let n = width * height;
    let mut on = vec![0u32; n];
    let mut off = vec![0u32; n];
    let mut drawn = 0;
    for ((&x, &y), &p) in events.x.iter().zip(events.y.iter()).zip(events.on.iter()) {
        let (x, y) = (usize::from(x), usize::from(y));
        if x < width && y < height {
            let i = y * width + x;
            if p {
                on[i] += 1;
            } else {
                off[i] += 1;
            }
            drawn += 1;
        }
    }
    let sat = saturation_count(on.iter().zip(&off).map(|(a, b)| a + b));
    let mut out = RgbImage::new(width, height, [0, 0, 0]);
    for (i, (&a, &b)) in on.iter().zip(&off).enumerate() {
        let total = a + b;
        if total == 0 {
            continue;
        }
        let bright = event_brightness(total, sat);
        let share_on = a as f32 / total as f32;
        let mut c = [0u8; 3];
        for k in 0..3 {
            let mix =
                f32::from(ON_COLOUR[k]) * share_on + f32::from(OFF_COLOUR[k]) * (1.0 - share_on);
            c[k] = (mix * bright).round().clamp(0.0, 255.0) as u8;
        }
        out.put(i % width.max(1), i / width.max(1), c);
    }
    (out, drawn)
}

/// Depth (m) in false colour: Turbo (its 0.1–0.95 part) on inverse depth over the finite
/// positive range of the image, so near things are red, far ones blue, and
/// the colour resolves most where the defocus does (near the camera).
/// Non-finite or non-positive depth (no hit, sky) is black.
pub fn depth_to_rgb(depth_m: &Image<f32>) -> RgbImage {
    let mut lo = f32::INFINITY;
    let mut hi = f32::NEG_INFINITY;
    for &z in depth_m.data.iter().filter(|z| z.is_finite() && **z > 0.0) {
        lo = lo.min(z);
        hi = hi.max(z);
    }
    if lo > hi {
        return RgbImage::new(depth_m.width, depth_m.height, [0, 0, 0]);
    }
    depth_to_rgb_range(depth_m, lo, hi)
}

/// [`depth_to_rgb`] over a fixed range `near_m..far_m` (clamped outside),
/// to compare several images on one scale.
pub fn depth_to_rgb_range(depth_m: &Image<f32>, near_m: f32, far_m: f32) -> RgbImage {
    let lut = Colormap::Turbo.lut();
    let (inv_near, inv_far) = (1.0 / near_m, 1.0 / far_m);
    let span = inv_near - inv_far;
    let mut data = Vec::with_capacity(3 * depth_m.data.len());
    for &z in &depth_m.data {
        let c = if z.is_finite() && z > 0.0 {
            let t = if span.abs() > 0.0 && span.is_finite() {
                (1.0 / z - inv_far) / span
            } else {
                1.0
            };
            lut[(t * 255.0).round().clamp(0.0, 255.0) as usize]
        } else if z == f32::INFINITY {
            // Infinitely far (no hit): the far end of the scale.
            lut[0]
        } else {
            NAN_COLOUR
        };
        data.extend_from_slice(&c);
    }
    RgbImage {
        width: depth_m.width,
        height: depth_m.height,
        data,
    }
}

/// Circle-of-confusion diameters (px) in inferno, `0..max_px` (`None`: the
/// image's largest finite value), so in-focus is black and blur glows.
pub fn coc_to_rgb(coc_px: &Image<f32>, max_px: Option<f32>) -> RgbImage {
    let hi = max_px
        .or_else(|| value_range(coc_px).map(|r| r.1))
        .unwrap_or(1.0);
    apply_colormap(
        coc_px,
        Colormap::Inferno,
        Some((0.0, hi.max(f32::MIN_POSITIVE))),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn published_endpoints() {
        // matplotlib's tables: viridis #440154 → #fde725, inferno #000004 → #fcffa4.
        assert_eq!(Colormap::Viridis.rgb(0.0), [0x44, 0x01, 0x54]);
        assert_eq!(Colormap::Viridis.rgb(1.0), [0xfd, 0xe7, 0x25]);
        assert_eq!(Colormap::Inferno.rgb(0.0), [0x00, 0x00, 0x04]);
        assert_eq!(Colormap::Inferno.rgb(1.0), [0xfc, 0xff, 0xa4]);
        assert_eq!(Colormap::Grey.rgb(0.5), [128, 128, 128]);
    }

    #[test]
    fn perceptual_maps_rise_in_lightness() {
        // Perceptual uniformity implies monotone lightness; check luma rises.
        for cm in [
            Colormap::Inferno,
            Colormap::Viridis,
            Colormap::Magma,
            Colormap::Cividis,
            Colormap::Grey,
        ] {
            let lut = cm.lut();
            let luma = |c: Rgb| {
                0.2126 * f32::from(c[0]) + 0.7152 * f32::from(c[1]) + 0.0722 * f32::from(c[2])
            };
            for i in (0..256).step_by(16).skip(1) {
                assert!(luma(lut[i]) > luma(lut[i - 16]), "{} at {i}", cm.name());
            }
        }
    }

    #[test]
    fn apply_maps_range_and_specials() {
        let img = Image::from_vec(5, 1, vec![0.0, 5.0, 10.0, f32::NAN, f32::INFINITY])
            .unwrap_or_default();
        let rgb = apply_colormap(&img, Colormap::Grey, Some((0.0, 10.0)));
        assert_eq!(rgb.get(0, 0), Some([0; 3]));
        assert_eq!(rgb.get(1, 0), Some([128; 3]));
        assert_eq!(rgb.get(2, 0), Some([255; 3]));
        assert_eq!(rgb.get(3, 0), Some(NAN_COLOUR));
        assert_eq!(rgb.get(4, 0), Some([255; 3]));
        // Auto range ignores NaN and ∞.
        assert_eq!(value_range(&img), Some((0.0, 10.0)));
        let auto = apply_colormap(&img, Colormap::Grey, None);
        assert_eq!(auto, rgb);
    }

    #[test]
    fn percentiles_ignore_outliers() {
        let mut data: Vec<f32> = (0..1000).map(|i| i as f32).collect();
        data[7] = 1e9;
        let img = Image::from_vec(1000, 1, data).unwrap_or_default();
        let (lo, hi) = percentile_range(&img, 0.0, 0.99).unwrap_or_default();
        assert_eq!(lo, 0.0);
        assert!((985.0..=995.0).contains(&hi), "{hi}");
    }

    #[test]
    fn srgb_transfer_known_values() {
        assert_eq!(linear_to_srgb8(0.0), 0);
        assert_eq!(linear_to_srgb8(1.0), 255);
        // 18 % grey is sRGB ≈ 118; 0.5 linear ≈ 188.
        assert_eq!(linear_to_srgb8(0.18), 118);
        assert_eq!(linear_to_srgb8(0.5), 188);
        assert_eq!(linear_to_srgb8(f32::NAN), 0);
    }

    #[test]
    fn tone_map_exposure_rule() {
        // 100 pixels 0..99 linear; p99 = 98 → white; 49 → 0.5 linear → 188.
        let data: Vec<f32> = (0..100).map(|i| i as f32).collect();
        let img = Image::from_vec(100, 1, data).unwrap_or_default();
        let rgb = tone_map_luminance(&img);
        assert_eq!(rgb.get(98, 0), Some([255; 3]));
        assert_eq!(rgb.get(99, 0), Some([255; 3]));
        assert_eq!(rgb.get(49, 0), Some([188; 3]));
        assert_eq!(rgb.get(0, 0), Some([0; 3]));
        // Scale invariance: units do not matter.
        let img2 = Image::from_vec(100, 1, img.data.iter().map(|v| v * 1e-3).collect())
            .unwrap_or_default();
        assert_eq!(tone_map_luminance(&img2), rgb);
        // Dark image stays black rather than dividing by zero.
        let dark = Image::new(4, 4, 0.0f32);
        assert!(tone_map_luminance(&dark).data.iter().all(|&v| v == 0));
    }

    #[test]
    fn event_frame_black_background_bright_events() {
        let mut counts = Image::new(4, 2, 0u16);
        counts.data[1] = 1;
        counts.data[2] = 5;
        let rgb = event_frame_to_rgb(&counts);
        assert_eq!(rgb.get(0, 0), Some([0; 3]));
        let one = rgb.get(1, 0).unwrap_or_default();
        let five = rgb.get(2, 0).unwrap_or_default();
        assert!(one[0] > 100, "{one:?}");
        assert!(five[0] > one[0], "{five:?} vs {one:?}");
    }

    #[test]
    fn events_by_polarity() {
        let t = [0i64, 1, 2, 3];
        let x = [0u16, 1, 1, 9];
        let y = [0u16, 0, 0, 9];
        let on = [true, false, false, true];
        let s = EventSlice {
            t_us: &t,
            x: &x,
            y: &y,
            on: &on,
        };
        let (rgb, n) = events_to_rgb(&s, 3, 1);
        assert_eq!(n, 3, "the out-of-bounds event is skipped");
        let c_on = rgb.get(0, 0).unwrap_or_default();
        let c_off = rgb.get(1, 0).unwrap_or_default();
        assert!(c_on[2] > c_on[0], "ON is blue: {c_on:?}");
        assert!(c_off[0] > c_off[2], "OFF is orange: {c_off:?}");
        assert_eq!(rgb.get(2, 0), Some([0; 3]));
    }

    #[test]
    fn depth_near_is_warm_far_is_cool() {
        let img =
            Image::from_vec(5, 1, vec![0.5, 1.0, 10.0, f32::INFINITY, -1.0]).unwrap_or_default();
        let rgb = depth_to_rgb(&img);
        let near = rgb.get(0, 0).unwrap_or_default();
        let mid = rgb.get(1, 0).unwrap_or_default();
        assert!(near[0] > 100 && near[0] > 2 * near[2], "near red: {near:?}");
        // 1 m on a 0.5–10 m inverse scale sits at t ≈ 0.47: green-cyan, not red.
        assert!(mid[1] > mid[0], "mid: {mid:?}");
        assert_eq!(rgb.get(2, 0), Some(Colormap::Turbo.rgb(0.0)));
        assert_eq!(rgb.get(3, 0), rgb.get(2, 0), "∞ is as far as the far end");
        assert_eq!(rgb.get(4, 0), Some(NAN_COLOUR));
    }
}
