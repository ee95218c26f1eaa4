//! Charts: the top view of a trial (trajectory.png, Fig. 3), line plots
//! (SR vs N, sharpness ratio vs N) and grouped bar charts (SR by density).
//!
//! plotters draws the axes, grid, tick labels and line series; shapes that
//! must be to scale or smooth (trunks, paths, markers) and every chart's
//! legend ([`legend`]) are drawn with this crate's antialiased primitives
//! in the same pixel mapping.

mod bars;
mod heatmap;
mod legend;
mod lines;
mod top_view;

pub use bars::{BarChart, BarSeries, plot_bars};
pub use heatmap::{HeatMap, plot_heatmap};
pub use lines::{LineOptions, LinePlot, Series, plot_lines, plot_lines_with};
pub use top_view::{
    Disc, PathLine, TopView, TopViewMapping, plot_top_view, top_view_height_for, top_view_mapping,
    validate_top_view,
};

use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::Ranged;
use plotters::prelude::*;

use crate::VizError;
use crate::compose::INK;
use crate::rgb::Rgb;
use crate::text::register_plotters_font;

/// A categorical palette (Tableau 10) for series and paths.
pub const PALETTE: [Rgb; 10] = {
    let t = colorous::TABLEAU10;
    [
        [t[0].r, t[0].g, t[0].b],
        [t[1].r, t[1].g, t[1].b],
        [t[2].r, t[2].g, t[2].b],
        [t[3].r, t[3].g, t[3].b],
        [t[4].r, t[4].g, t[4].b],
        [t[5].r, t[5].g, t[5].b],
        [t[6].r, t[6].g, t[6].b],
        [t[7].r, t[7].g, t[7].b],
        [t[8].r, t[8].g, t[8].b],
        [t[9].r, t[9].g, t[9].b],
    ]
};

/// The `i`-th palette colour (cycling).
pub fn palette(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// Tick label font height, px.
const LABEL_PX: u32 = 14;
/// Axis description font height, px.
const DESC_PX: u32 = 16;
/// Chart title font height, px.
const TITLE_PX: u32 = 20;
/// The font family plotters is asked for (the embedded DejaVu Sans).
const FONT: &str = "sans-serif";
/// Space around a chart's plotting area and its label areas, px.
const CHART_MARGIN_PX: u32 = 14;
/// Width of the band left of the plot for y tick labels and description, px.
const Y_LABEL_AREA_PX: u32 = 64;
/// Major grid lines.
const GRID_BOLD: Rgb = [225, 225, 225];
/// Minor grid lines (at most [`MINOR_LINES`] between two major ones).
const GRID_LIGHT: Rgb = [243, 243, 243];
/// Minor grid lines between two major ones.
const MINOR_LINES: usize = 4;
/// The axis lines.
const AXIS: Rgb = [120, 120, 120];

fn rgbc(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// The embedded font registered with plotters, or why not.
fn require_font(chart: &str) -> Result<(), VizError> {
    if register_plotters_font() {
        Ok(())
    } else {
        Err(VizError::plot(chart, "the embedded font was rejected"))
    }
}

/// The picture size as plotters wants it, if it is at least
/// `min` and at most 2²⁸ pixels.
fn check_size(
    what: &str,
    w: usize,
    h: usize,
    (min_w, min_h): (usize, usize),
) -> Result<(u32, u32), VizError> {
    if w < min_w || h < min_h {
        return Err(VizError::invalid(
            format!("{what} size"),
            format!("{w}×{h} px is smaller than the minimum {min_w}×{min_h}"),
        ));
    }
    match (u32::try_from(w), u32::try_from(h)) {
        (Ok(a), Ok(b)) if w.saturating_mul(h) <= 1 << 28 => Ok((a, b)),
        _ => Err(VizError::invalid(
            format!("{what} size"),
            format!("{w}×{h} px is too large"),
        )),
    }
}

/// A tick label with as few decimals as the value needs (up to 3): "5",
/// "2.5", "0.125"; a value under 0.001 in exponent form, "1e-4".
pub(crate) fn short_num(v: f64) -> String {
    for d in 0..3usize {
        let p = 10f64.powi(d as i32);
        if ((v * p).round() - v * p).abs() < 1e-6 * p.max(v.abs()) {
            return format!("{:.d$}", if v.abs() < 1e-12 { 0.0 } else { v });
        }
    }
    if v != 0.0 && v.abs() < 1e-3 {
        // Three decimals would print it as 0.000 (a noise-free sensor's
        // 0.0001 Hz on a log axis).
        return format!("{v:e}");
    }
    format!("{v:.3}")
}

/// [`short_num`] as plotters' label formatter.
fn tick_label(v: &f64) -> String {
    short_num(*v)
}

/// `a` over `b` with opacity `alpha_a`.
fn blend_rgb(a: Rgb, b: Rgb, alpha_a: f32) -> Rgb {
    let mut c = [0u8; 3];
    for k in 0..3 {
        c[k] = (f32::from(a[k]) * alpha_a + f32::from(b[k]) * (1.0 - alpha_a)).round() as u8;
    }
    c
}

fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

/// The smallest and largest finite value, if any.
fn data_range(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// `(lo, hi)` widened by `frac` of its span on each side (an empty range
/// by 10 % of its value, or by 1 at zero).
fn pad_range((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    if hi > lo {
        let d = (hi - lo) * frac;
        (lo - d, hi + d)
    } else {
        let d = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        (lo - d, hi + d)
    }
}

/// The look every chart's axes share: descriptions, tick label fonts, y
/// ticks as [`short_num`], light grid, grey axes. Callers add what
/// differs (x tick labels, or none).
fn style_mesh<X, Y, DB>(mesh: &mut MeshStyle<'_, '_, X, Y, DB>, x_desc: &str, y_desc: &str)
where
    X: Ranged,
    Y: Ranged<ValueType = f64>,
    DB: DrawingBackend,
{
    mesh.x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, LABEL_PX).into_font().color(&rgbc(INK)))
        .axis_desc_style((FONT, DESC_PX).into_font().color(&rgbc(INK)))
        .y_label_formatter(&tick_label)
        .max_light_lines(MINOR_LINES)
        .bold_line_style(rgbc(GRID_BOLD))
        .light_line_style(rgbc(GRID_LIGHT))
        .axis_style(rgbc(AXIS));
}

#[cfg(test)]
mod tests {
    use super::short_num;

    #[test]
    fn tick_labels_keep_what_the_value_needs() {
        assert_eq!(short_num(5.0), "5");
        assert_eq!(short_num(2.5), "2.5");
        assert_eq!(short_num(0.125), "0.125");
        assert_eq!(short_num(0.043), "0.043");
        assert_eq!(short_num(0.0), "0");
        assert_eq!(short_num(0.0001), "1e-4");
        assert_eq!(short_num(0.00015), "1.5e-4");
    }
}
