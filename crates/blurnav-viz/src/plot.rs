//! Charts: the top view of a trial (trajectory.png, Fig. 3), line plots
//! (SR vs N, sharpness ratio vs N) and grouped bar charts (SR by density).
//!
//! plotters draws the axes, grid, tick labels and line series; shapes that
//! must be to scale or smooth (trunks, paths, markers) and the legends of
//! the top view and bar chart are drawn with this crate's antialiased
//! primitives in the same pixel mapping.

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use crate::VizError;
use crate::compose::{BACKGROUND, INK, format_tick, nice_ticks};
use crate::draw::{MarkerShape, MarkerStyle, draw_line, draw_marker, draw_polyline, fill_circle};
use crate::rgb::{Rgb, RgbImage};
use crate::text::{Anchor, TextStyle, draw_text, register_plotters_font, text_size};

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

const LABEL_PX: u32 = 14;
const DESC_PX: u32 = 16;
const TITLE_PX: u32 = 20;
const FONT: &str = "sans-serif";
const TRUNK: Rgb = [139, 94, 60];
const TRUNK_EDGE: Rgb = [84, 55, 33];
const GOAL: Rgb = [46, 160, 67];
const START: Rgb = [40, 40, 40];
const WALL: Rgb = [90, 90, 90];

fn rgbc(c: Rgb) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

fn check_size(
    what: &str,
    w: usize,
    h: usize,
    min_w: usize,
    min_h: usize,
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

/// A tick label with as few decimals as the value needs (up to 3): "5", "2.5", "0.125".
pub(crate) fn short_num(v: f64) -> String {
    for d in 0..3usize {
        let p = 10f64.powi(d as i32);
        if ((v * p).round() - v * p).abs() < 1e-6 * p.max(v.abs()) {
            return format!("{:.d$}", if v.abs() < 1e-12 { 0.0 } else { v });
        }
    }
    format!("{v:.3}")
}

fn finite2(p: [f64; 2]) -> bool {
    p[0].is_finite() && p[1].is_finite()
}

// ---------------------------------------------------------------- top view

/// A vertical cylinder seen from above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disc {
    /// Centre (x, y) in world metres.
    pub center_xy_m: [f64; 2],
    /// Radius in metres.
    pub radius_m: f64,
}

/// One flown path.
#[derive(Debug, Clone, PartialEq)]
pub struct PathLine {
    /// Legend text, e.g. "defocus (f/1.6)".
    pub label: String,
    /// Line colour (e.g. [`palette`]`(i)`).
    pub colour: Rgb,
    /// Positions (x, y) in world metres, in flight order.
    pub points_xy_m: Vec<[f64; 2]>,
    /// Where the robot collided, if it did.
    pub collision_xy_m: Option<[f64; 2]>,
}

/// Everything a top view of a trial shows (world z up, x right, y up in the picture).
#[derive(Debug, Clone, PartialEq)]
pub struct TopView {
    /// Room corner with the smallest x and y, metres.
    pub room_min_xy_m: [f64; 2],
    /// Room corner with the largest x and y, metres.
    pub room_max_xy_m: [f64; 2],
    /// The trunks.
    pub trunks: Vec<Disc>,
    /// Start position, metres.
    pub start_xy_m: [f64; 2],
    /// Goal position, metres.
    pub goal_xy_m: [f64; 2],
    /// Radius of the goal region, metres.
    pub goal_radius_m: f64,
    /// Paths to draw, in legend order.
    pub paths: Vec<PathLine>,
}

/// The world → pixel mapping of a top view of a given size: equal scale
/// on both axes (a circle stays a circle).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TopViewMapping {
    /// Pixels per metre, the same on x and y.
    pub px_per_m: f64,
    /// Left edge of the plotting area, px.
    pub x0_px: f64,
    /// Top edge of the plotting area, px.
    pub y0_px: f64,
    /// Plotted world range in x, metres (the room with a small margin).
    pub x_range_m: (f64, f64),
    /// Plotted world range in y, metres.
    pub y_range_m: (f64, f64),
}

impl TopViewMapping {
    /// Pixel coordinates of a world point (continuous; pixel (i, j) spans [i, i+1) × [j, j+1)).
    pub fn to_px(&self, p: [f64; 2]) -> (f32, f32) {
        (
            (self.x0_px + (p[0] - self.x_range_m.0) * self.px_per_m) as f32,
            (self.y0_px + (self.y_range_m.1 - p[1]) * self.px_per_m) as f32,
        )
    }

    fn plot_w(&self) -> u32 {
        ((self.x_range_m.1 - self.x_range_m.0) * self.px_per_m).round() as u32
    }

    fn plot_h(&self) -> u32 {
        ((self.y_range_m.1 - self.y_range_m.0) * self.px_per_m).round() as u32
    }
}

const TV_LEFT_PX: usize = 70; // y tick labels + description
const TV_BOTTOM_PX: usize = 52; // x tick labels + description
const TV_MARGIN_PX: usize = 12;

struct LegendEntry {
    label: String,
    glyph: LegendGlyph,
}

enum LegendGlyph {
    Line(Rgb),
    Disc(Rgb),
    Ring(Rgb),
    Marker(MarkerStyle),
}

fn top_view_legend(view: &TopView) -> Vec<LegendEntry> {
    let mut v: Vec<LegendEntry> = view
        .paths
        .iter()
        .map(|p| LegendEntry {
            label: p.label.clone(),
            glyph: LegendGlyph::Line(p.colour),
        })
        .collect();
    v.push(LegendEntry {
        label: "start".into(),
        glyph: LegendGlyph::Marker(start_style()),
    });
    v.push(LegendEntry {
        label: "goal region".into(),
        glyph: LegendGlyph::Ring(GOAL),
    });
    if !view.trunks.is_empty() {
        v.push(LegendEntry {
            label: "trunk (to scale)".into(),
            glyph: LegendGlyph::Disc(TRUNK),
        });
    }
    if view.paths.iter().any(|p| p.collision_xy_m.is_some()) {
        v.push(LegendEntry {
            label: "collision".into(),
            glyph: LegendGlyph::Marker(collision_style(INK)),
        });
    }
    v
}

fn start_style() -> MarkerStyle {
    MarkerStyle {
        shape: MarkerShape::Dot,
        colour: START,
        size_px: 5.0,
        thickness_px: 2.0,
        outline: Some([255, 255, 255]),
    }
}

fn collision_style(colour: Rgb) -> MarkerStyle {
    MarkerStyle {
        outline: Some([0, 0, 0]),
        ..MarkerStyle::cross(colour, 7.0)
    }
}

const LEGEND_PX: f32 = 14.0;
const LEGEND_ROW_PX: f32 = 22.0;
const LEGEND_GLYPH_PX: f32 = 26.0;

fn legend_width(entries: &[LegendEntry]) -> usize {
    let w = entries
        .iter()
        .map(|e| text_size(&e.label, LEGEND_PX).0)
        .fold(0.0, f32::max);
    (w + LEGEND_GLYPH_PX + 24.0).ceil() as usize
}

/// Check a top view for values that would make a nonsense picture; the
/// error names the field.
pub fn validate_top_view(view: &TopView) -> Result<(), VizError> {
    let (lo, hi) = (view.room_min_xy_m, view.room_max_xy_m);
    if !(finite2(lo) && finite2(hi)) || hi[0] <= lo[0] || hi[1] <= lo[1] {
        return Err(VizError::invalid(
            "room_min_xy_m/room_max_xy_m",
            format!("room {lo:?}..{hi:?} m is empty or not finite"),
        ));
    }
    for (i, t) in view.trunks.iter().enumerate() {
        if !(finite2(t.center_xy_m) && t.radius_m.is_finite() && t.radius_m >= 0.0) {
            return Err(VizError::invalid(
                format!("trunks[{i}]"),
                format!("centre {:?} m, radius {} m", t.center_xy_m, t.radius_m),
            ));
        }
    }
    for (name, p) in [
        ("start_xy_m", view.start_xy_m),
        ("goal_xy_m", view.goal_xy_m),
    ] {
        if !finite2(p) {
            return Err(VizError::invalid(name, format!("{p:?} is not finite")));
        }
    }
    if !(view.goal_radius_m.is_finite() && view.goal_radius_m >= 0.0) {
        return Err(VizError::invalid(
            "goal_radius_m",
            format!("{} m must be finite and ≥ 0", view.goal_radius_m),
        ));
    }
    for (i, p) in view.paths.iter().enumerate() {
        if let Some(j) = p.points_xy_m.iter().position(|q| !finite2(*q)) {
            return Err(VizError::invalid(
                format!("paths[{i}].points_xy_m[{j}]"),
                format!("{:?} is not finite", p.points_xy_m[j]),
            ));
        }
        if let Some(c) = p.collision_xy_m.filter(|c| !finite2(*c)) {
            return Err(VizError::invalid(
                format!("paths[{i}].collision_xy_m"),
                format!("{c:?} is not finite"),
            ));
        }
    }
    Ok(())
}

/// Where [`plot_top_view`] puts the world in a `width_px × height_px` picture.
pub fn top_view_mapping(
    view: &TopView,
    width_px: usize,
    height_px: usize,
) -> Result<TopViewMapping, VizError> {
    validate_top_view(view)?;
    check_size("top view", width_px, height_px, 240, 160)?;
    let (lo, hi) = (view.room_min_xy_m, view.room_max_xy_m);
    let pad = 0.02 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let xr = (lo[0] - pad, hi[0] + pad);
    let yr = (lo[1] - pad, hi[1] + pad);
    let legend_w = legend_width(&top_view_legend(view)).min(width_px / 3);
    let avail_w =
        width_px.saturating_sub(TV_MARGIN_PX + TV_LEFT_PX + legend_w + TV_MARGIN_PX) as f64;
    let avail_h = height_px.saturating_sub(TV_MARGIN_PX + TV_BOTTOM_PX + TV_MARGIN_PX) as f64;
    let s = (avail_w / (xr.1 - xr.0)).min(avail_h / (yr.1 - yr.0));
    if !(s.is_finite() && s > 0.0) || avail_w < 40.0 || avail_h < 40.0 {
        return Err(VizError::invalid(
            "top view size",
            format!("{width_px}×{height_px} px leaves no room for the plot"),
        ));
    }
    // Snap the scale so the plot area is a whole number of pixels on both axes.
    let pw = ((xr.1 - xr.0) * s).floor();
    let s = pw / (xr.1 - xr.0);
    let ph = (yr.1 - yr.0) * s;
    let x0 = (TV_MARGIN_PX + TV_LEFT_PX) as f64 + ((avail_w - pw) / 2.0).floor();
    let y0 = TV_MARGIN_PX as f64 + ((avail_h - ph) / 2.0).floor();
    Ok(TopViewMapping {
        px_per_m: s,
        x0_px: x0,
        y0_px: y0,
        x_range_m: xr,
        y_range_m: yr,
    })
}

/// The picture height at which a top view `width_px` wide has no empty
/// band above and below the room (equal aspect fixes one from the other).
pub fn top_view_height_for(view: &TopView, width_px: usize) -> usize {
    let (lo, hi) = (view.room_min_xy_m, view.room_max_xy_m);
    let (dx, dy) = (hi[0] - lo[0], hi[1] - lo[1]);
    let pad = 0.02 * dx.max(dy);
    let legend_w = legend_width(&top_view_legend(view)).min(width_px / 3);
    let avail_w =
        width_px.saturating_sub(TV_MARGIN_PX + TV_LEFT_PX + legend_w + TV_MARGIN_PX) as f64;
    let legend_h = LEGEND_ROW_PX as f64 * top_view_legend(view).len() as f64 + 8.0;
    let plot_h = if dx > 0.0 && dy > 0.0 {
        avail_w * (dy + 2.0 * pad) / (dx + 2.0 * pad)
    } else {
        0.0
    };
    let plot_h = if plot_h.is_finite() {
        plot_h.max(legend_h)
    } else {
        legend_h
    };
    (plot_h.ceil() as usize + TV_MARGIN_PX + TV_BOTTOM_PX + TV_MARGIN_PX).max(160)
}

fn draw_legend(img: &mut RgbImage, entries: &[LegendEntry], x: f32, y: f32, max_w: f32) {
    let h = LEGEND_ROW_PX * entries.len() as f32 + 8.0;
    let w = max_w.min(legend_width(entries) as f32);
    img.fill_rect(x as i64, y as i64, w as usize, h as usize, BACKGROUND);
    crate::draw::draw_rect(img, x, y, w, h, [190, 190, 190], 1.0);
    for (i, e) in entries.iter().enumerate() {
        let cy = y + 4.0 + LEGEND_ROW_PX * (i as f32 + 0.5);
        let gx = x + 8.0;
        let gc = gx + LEGEND_GLYPH_PX / 2.0;
        match &e.glyph {
            LegendGlyph::Line(c) => draw_line(img, (gx, cy), (gx + LEGEND_GLYPH_PX, cy), *c, 3.0),
            LegendGlyph::Disc(c) => fill_circle(img, gc, cy, 6.0, *c),
            LegendGlyph::Ring(c) => {
                fill_circle(img, gc, cy, 7.0, blend_rgb(*c, BACKGROUND, 0.25));
                crate::draw::draw_circle(img, gc, cy, 7.0, *c, 2.0);
            }
            LegendGlyph::Marker(m) => draw_marker(
                img,
                gc,
                cy,
                MarkerStyle {
                    size_px: m.size_px.min(6.0),
                    ..*m
                },
            ),
        }
        let label_x = gx + LEGEND_GLYPH_PX + 8.0;
        let (s, size) = fit_label(&e.label, x + w - label_x - 4.0);
        draw_text(
            img,
            &s,
            label_x,
            cy,
            &TextStyle::new(size, INK).anchored(Anchor::CenterLeft),
        );
    }
}

fn fit_label(s: &str, max_w: f32) -> (String, f32) {
    if text_size(s, LEGEND_PX).0 <= max_w {
        return (s.to_string(), LEGEND_PX);
    }
    let chars: Vec<char> = s.chars().collect();
    for n in (0..chars.len()).rev() {
        let t: String = chars[..n].iter().collect::<String>() + "…";
        if text_size(&t, LEGEND_PX).0 <= max_w {
            return (t, LEGEND_PX);
        }
    }
    (String::new(), LEGEND_PX)
}

fn blend_rgb(a: Rgb, b: Rgb, alpha_a: f32) -> Rgb {
    let mut c = [0u8; 3];
    for k in 0..3 {
        c[k] = (f32::from(a[k]) * alpha_a + f32::from(b[k]) * (1.0 - alpha_a)).round() as u8;
    }
    c
}

/// Draw the axes of a chart whose plotting area is `[x0, x0+pw) × [y0, y0+ph)`.
#[allow(clippy::too_many_arguments)]
fn draw_axes_frame(
    buf: &mut [u8],
    size: (u32, u32),
    area: (u32, u32, u32, u32),
    xr: (f64, f64),
    yr: (f64, f64),
    x_desc: &str,
    y_desc: &str,
    chart: &str,
) -> Result<(), VizError> {
    let err = |e| VizError::plot(chart, e);
    let (x0, y0, pw, ph) = area;
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    let region = root.margin(
        y0,
        size.1.saturating_sub(y0 + ph + TV_BOTTOM_PX as u32),
        x0.saturating_sub(TV_LEFT_PX as u32),
        size.0.saturating_sub(x0 + pw),
    );
    let mut chart = ChartBuilder::on(&region)
        .x_label_area_size(TV_BOTTOM_PX as u32)
        .y_label_area_size(TV_LEFT_PX as u32)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_desc)
        .label_style((FONT, LABEL_PX).into_font().color(&rgbc(INK)))
        .axis_desc_style((FONT, DESC_PX).into_font().color(&rgbc(INK)))
        .x_label_formatter(&|v| short_num(*v))
        .y_label_formatter(&|v| short_num(*v))
        .max_light_lines(4)
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(RGBColor(243, 243, 243))
        .axis_style(RGBColor(120, 120, 120))
        .draw()
        .map_err(err)?;
    root.present().map_err(err)?;
    Ok(())
}

/// The top view of a trial: trunks as discs to scale (equal aspect), the
/// room's walls, start, goal region, every path with a legend entry, and
/// a × where a path collided. `width_px × height_px` at least 240×160.
pub fn plot_top_view(
    view: &TopView,
    width_px: usize,
    height_px: usize,
) -> Result<RgbImage, VizError> {
    if !register_plotters_font() {
        return Err(VizError::plot("top view", "the embedded font was rejected"));
    }
    let m = top_view_mapping(view, width_px, height_px)?;
    let size = check_size("top view", width_px, height_px, 240, 160)?;
    let mut img = RgbImage::new(width_px, height_px, BACKGROUND);
    let area = (m.x0_px as u32, m.y0_px as u32, m.plot_w(), m.plot_h());
    draw_axes_frame(
        &mut img.data,
        size,
        area,
        m.x_range_m,
        m.y_range_m,
        "x (m)",
        "y (m)",
        "top view",
    )?;
    let s = m.px_per_m as f32;
    // Walls.
    let (a, b) = (m.to_px(view.room_min_xy_m), m.to_px(view.room_max_xy_m));
    crate::draw::draw_rect(&mut img, a.0, b.1, b.0 - a.0, a.1 - b.1, WALL, 2.5);
    // Goal region under everything else.
    let g = m.to_px(view.goal_xy_m);
    let gr = (view.goal_radius_m as f32 * s).max(3.0);
    fill_circle(&mut img, g.0, g.1, gr, blend_rgb(GOAL, BACKGROUND, 0.22));
    crate::draw::draw_circle(&mut img, g.0, g.1, gr, GOAL, 2.0);
    for t in &view.trunks {
        let c = m.to_px(t.center_xy_m);
        let r = t.radius_m as f32 * s;
        fill_circle(&mut img, c.0, c.1, r, TRUNK_EDGE);
        fill_circle(&mut img, c.0, c.1, (r - 1.2).max(r * 0.6), TRUNK);
    }
    for p in &view.paths {
        let pts: Vec<(f32, f32)> = p.points_xy_m.iter().map(|&q| m.to_px(q)).collect();
        // A thin white casing keeps overlapping paths apart.
        draw_polyline(&mut img, &pts, [255, 255, 255], 4.5);
        draw_polyline(&mut img, &pts, p.colour, 2.5);
    }
    let st = m.to_px(view.start_xy_m);
    draw_marker(&mut img, st.0, st.1, start_style());
    draw_marker(
        &mut img,
        g.0,
        g.1,
        MarkerStyle {
            shape: MarkerShape::Plus,
            colour: GOAL,
            size_px: 6.0,
            thickness_px: 2.0,
            outline: None,
        },
    );
    for p in &view.paths {
        if let Some(c) = p.collision_xy_m {
            let c = m.to_px(c);
            draw_marker(&mut img, c.0, c.1, collision_style(p.colour));
        }
    }
    let entries = top_view_legend(view);
    let lx = (m.x0_px + f64::from(m.plot_w())) as f32 + 12.0;
    draw_legend(
        &mut img,
        &entries,
        lx,
        m.y0_px as f32,
        width_px as f32 - lx - 4.0,
    );
    Ok(img)
}

// ---------------------------------------------------------------- line plot

/// One line of a [`LinePlot`].
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points in drawing order; non-finite points break the line.
    pub points: Vec<[f64; 2]>,
}

/// A line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct LinePlot {
    /// Caption above the chart.
    pub title: String,
    /// x axis description with unit, e.g. "f-number N".
    pub x_label: String,
    /// y axis description with unit, e.g. "success rate (%)".
    pub y_label: String,
    /// The lines, coloured by [`palette`] in order.
    pub series: Vec<Series>,
    /// Logarithmic x axis (every x must then be > 0).
    pub log_x: bool,
}

/// Extra knobs for [`plot_lines_with`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineOptions {
    /// Fixed y range; default: the data's range padded by 5 %.
    pub y_range: Option<(f64, f64)>,
    /// Fixed x range; default: the data's range (padded by 3 % on a linear axis).
    pub x_range: Option<(f64, f64)>,
    /// Hide the point markers (default: drawn).
    pub hide_markers: bool,
}

/// A line chart with [`LineOptions::default`].
pub fn plot_lines(
    plot: &LinePlot,
    width_px: usize,
    height_px: usize,
) -> Result<RgbImage, VizError> {
    plot_lines_with(plot, &LineOptions::default(), width_px, height_px)
}

fn data_range(vals: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

fn pad_range((lo, hi): (f64, f64), frac: f64) -> (f64, f64) {
    if hi > lo {
        let d = (hi - lo) * frac;
        (lo - d, hi + d)
    } else {
        let d = if lo.abs() > 0.0 { lo.abs() * 0.1 } else { 1.0 };
        (lo - d, hi + d)
    }
}

/// A line chart: title, axis labels, one coloured line with point markers
/// per series, a legend; optional log x axis.
pub fn plot_lines_with(
    plot: &LinePlot,
    opts: &LineOptions,
    width_px: usize,
    height_px: usize,
) -> Result<RgbImage, VizError> {
    if !register_plotters_font() {
        return Err(VizError::plot(
            &plot.title,
            "the embedded font was rejected",
        ));
    }
    let size = check_size("line plot", width_px, height_px, 200, 150)?;
    if plot.log_x {
        for (i, s) in plot.series.iter().enumerate() {
            if let Some(j) = s
                .points
                .iter()
                .position(|p| p[0].is_finite() && p[0] <= 0.0)
            {
                return Err(VizError::invalid(
                    format!("series[{i}].points[{j}]"),
                    format!("x = {} on a log axis (must be > 0)", s.points[j][0]),
                ));
            }
        }
    }
    let xs = || {
        plot.series
            .iter()
            .flat_map(|s| s.points.iter().filter(|p| finite2(**p)).map(|p| p[0]))
    };
    let ys = || {
        plot.series
            .iter()
            .flat_map(|s| s.points.iter().filter(|p| finite2(**p)).map(|p| p[1]))
    };
    let xr = match opts.x_range {
        Some(r) => r,
        None => {
            let r = data_range(xs()).unwrap_or((1.0, 10.0));
            if plot.log_x {
                if r.1 > r.0 {
                    (r.0 / 1.1, r.1 * 1.1)
                } else {
                    (r.0 / 2.0, r.1 * 2.0)
                }
            } else {
                pad_range(r, 0.03)
            }
        }
    };
    let yr = opts
        .y_range
        .unwrap_or_else(|| pad_range(data_range(ys()).unwrap_or((0.0, 1.0)), 0.05));
    for (name, r) in [("x range", xr), ("y range", yr)] {
        if !(r.0.is_finite() && r.1.is_finite() && r.1 > r.0)
            || (name == "x range" && plot.log_x && r.0 <= 0.0)
        {
            return Err(VizError::invalid(
                name,
                format!("{r:?} is empty or not finite"),
            ));
        }
    }
    let mut img = RgbImage::new(width_px, height_px, BACKGROUND);
    {
        let root = BitMapBackend::with_buffer(&mut img.data, size).into_drawing_area();
        if plot.log_x {
            // Label a log axis at the data's own x values when there are few
            // (f-numbers 1.4, 2.8, 5.6 …), which decade ticks would not show.
            let mut xv: Vec<f64> = xs().filter(|x| *x >= xr.0 && *x <= xr.1).collect();
            xv.sort_by(f64::total_cmp);
            xv.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-9);
            if (2..=12).contains(&xv.len()) {
                draw_line_chart(
                    &root,
                    plot,
                    opts,
                    (xr.0..xr.1).log_scale().with_key_points(xv),
                    yr,
                )?;
            } else {
                draw_line_chart(&root, plot, opts, (xr.0..xr.1).log_scale(), yr)?;
            }
        } else {
            draw_line_chart(&root, plot, opts, xr.0..xr.1, yr)?;
        }
        root.present().map_err(|e| VizError::plot(&plot.title, e))?;
    }
    Ok(img)
}

fn draw_line_chart<'a, X>(
    root: &DrawingArea<BitMapBackend<'a>, Shift>,
    plot: &LinePlot,
    opts: &LineOptions,
    x_spec: X,
    yr: (f64, f64),
) -> Result<(), VizError>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let err = |e| VizError::plot(&plot.title, e);
    let mut chart = ChartBuilder::on(root)
        .caption(&plot.title, (FONT, TITLE_PX).into_font().color(&rgbc(INK)))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(64)
        .build_cartesian_2d(x_spec, yr.0..yr.1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(plot.x_label.as_str())
        .y_desc(plot.y_label.as_str())
        .label_style((FONT, LABEL_PX).into_font().color(&rgbc(INK)))
        .axis_desc_style((FONT, DESC_PX).into_font().color(&rgbc(INK)))
        .x_label_formatter(&|v| short_num(*v))
        .y_label_formatter(&|v| short_num(*v))
        .max_light_lines(4)
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(RGBColor(243, 243, 243))
        .axis_style(RGBColor(120, 120, 120))
        .draw()
        .map_err(err)?;
    for (i, s) in plot.series.iter().enumerate() {
        let colour = rgbc(palette(i));
        let style = ShapeStyle {
            color: colour.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        // Non-finite points split the line into runs.
        let mut first = true;
        for run in s.points.split(|p| !finite2(*p)).filter(|r| !r.is_empty()) {
            let ann = chart
                .draw_series(LineSeries::new(run.iter().map(|p| (p[0], p[1])), style))
                .map_err(err)?;
            if first && !s.label.is_empty() {
                ann.label(s.label.as_str()).legend(move |(x, y)| {
                    PathElement::new(
                        vec![(x, y), (x + 22, y)],
                        ShapeStyle {
                            stroke_width: 3,
                            ..style
                        },
                    )
                });
            }
            first = false;
            if !opts.hide_markers {
                chart
                    .draw_series(
                        run.iter()
                            .map(|p| Circle::new((p[0], p[1]), 3, colour.filled())),
                    )
                    .map_err(err)?;
            }
        }
    }
    if plot
        .series
        .iter()
        .any(|s| !s.label.is_empty() && s.points.iter().any(|p| finite2(*p)))
    {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT, LABEL_PX).into_font().color(&rgbc(INK)))
            .background_style(WHITE.mix(0.9))
            .border_style(RGBColor(190, 190, 190))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}

// ---------------------------------------------------------------- bar chart

/// One group member of a [`BarChart`] (e.g. one method).
#[derive(Debug, Clone, PartialEq)]
pub struct BarSeries {
    /// Legend text.
    pub label: String,
    /// One value per category; NaN = not run (no bar, "n/a" printed).
    pub values: Vec<f64>,
}

/// A grouped bar chart: categories along x (e.g. trunk densities), one bar
/// per series in each group (e.g. per method).
#[derive(Debug, Clone, PartialEq)]
pub struct BarChart {
    /// Caption above the chart.
    pub title: String,
    /// Category axis description, e.g. "trunk density (per 100 m²)".
    pub x_label: String,
    /// Value axis description with unit, e.g. "success rate (%)".
    pub y_label: String,
    /// Category names, left to right.
    pub categories: Vec<String>,
    /// The series, coloured by [`palette`] in order.
    pub series: Vec<BarSeries>,
    /// Top of the value axis; default: the largest value + 10 % (use 100 for percentages).
    pub y_max: Option<f64>,
}

/// Height of the title band of a bar chart, px.
const BAR_TITLE_BAND: u32 = 26;

/// A grouped bar chart with values printed above the bars and a legend.
/// Bars start at 0; values must be ≥ 0 or NaN.
pub fn plot_bars(
    chart: &BarChart,
    width_px: usize,
    height_px: usize,
) -> Result<RgbImage, VizError> {
    if !register_plotters_font() {
        return Err(VizError::plot(
            &chart.title,
            "the embedded font was rejected",
        ));
    }
    let size = check_size("bar chart", width_px, height_px, 200, 150)?;
    let n_cat = chart.categories.len();
    if n_cat == 0 {
        return Err(VizError::invalid("categories", "no categories"));
    }
    for (i, s) in chart.series.iter().enumerate() {
        if s.values.len() != n_cat {
            return Err(VizError::invalid(
                format!("series[{i}].values"),
                format!("{} values for {n_cat} categories", s.values.len()),
            ));
        }
        if let Some(j) = s.values.iter().position(|v| v.is_infinite() || *v < 0.0) {
            return Err(VizError::invalid(
                format!("series[{i}].values[{j}]"),
                format!("{} (must be finite and ≥ 0, or NaN)", s.values[j]),
            ));
        }
    }
    let vmax =
        data_range(chart.series.iter().flat_map(|s| s.values.iter().copied())).map_or(1.0, |r| r.1);
    let y_max = chart
        .y_max
        .unwrap_or(if vmax > 0.0 { vmax * 1.12 } else { 1.0 });
    if !(y_max.is_finite() && y_max > 0.0) {
        return Err(VizError::invalid(
            "y_max",
            format!("{y_max} must be finite and > 0"),
        ));
    }
    let n_ser = chart.series.len().max(1);
    let group_w = 0.8;
    let bar_w = group_w / n_ser as f64;
    let mut img = RgbImage::new(width_px, height_px, BACKGROUND);
    let legend_h = if chart.series.len() > 1 { 28 } else { 0 };
    // (category centre x, baseline y) and per bar (x0, x1, top y, value, colour) in pixels.
    let mut cat_px = Vec::with_capacity(n_cat);
    let mut bars = Vec::new();
    let legend_y;
    {
        let err = |e| VizError::plot(&chart.title, e);
        let root = BitMapBackend::with_buffer(&mut img.data, size).into_drawing_area();
        // Title and legend are drawn below by this crate, above the plot:
        // plotters would repeat the x description in a top label area.
        let mut c = ChartBuilder::on(&root)
            .margin(14)
            .margin_top(14 + BAR_TITLE_BAND + legend_h + 8)
            .x_label_area_size(52)
            .y_label_area_size(64)
            .build_cartesian_2d(-0.5..n_cat as f64 - 0.5, 0.0..y_max)
            .map_err(err)?;
        c.configure_mesh()
            .disable_x_mesh()
            .x_labels(0)
            .x_desc(chart.x_label.as_str())
            .y_desc(chart.y_label.as_str())
            .label_style((FONT, LABEL_PX).into_font().color(&rgbc(INK)))
            .axis_desc_style((FONT, DESC_PX).into_font().color(&rgbc(INK)))
            .y_label_formatter(&|v| short_num(*v))
            .max_light_lines(4)
            .bold_line_style(RGBColor(225, 225, 225))
            .light_line_style(RGBColor(243, 243, 243))
            .axis_style(RGBColor(120, 120, 120))
            .draw()
            .map_err(err)?;
        for (k, s) in chart.series.iter().enumerate() {
            let colour = palette(k);
            for (i, &v) in s.values.iter().enumerate() {
                let x0 = i as f64 - group_w / 2.0 + k as f64 * bar_w;
                let x1 = x0 + bar_w * 0.92;
                if v.is_finite() {
                    c.draw_series(std::iter::once(Rectangle::new(
                        [(x0, 0.0), (x1, v.min(y_max))],
                        rgbc(colour).filled(),
                    )))
                    .map_err(err)?;
                }
                let (px0, py) =
                    c.backend_coord(&(x0, if v.is_finite() { v.min(y_max) } else { 0.0 }));
                let (px1, _) = c.backend_coord(&(x1, 0.0));
                bars.push((px0, px1, py, v));
            }
        }
        for i in 0..n_cat {
            cat_px.push(c.backend_coord(&(i as f64, 0.0)));
        }
        legend_y = c.plotting_area().get_pixel_range().1.start - legend_h as i32 - 8;
        root.present().map_err(err)?;
    }
    // Category names under the axis, values above the bars.
    for (name, (x, y)) in chart.categories.iter().zip(&cat_px) {
        draw_text(
            &mut img,
            name,
            *x as f32,
            *y as f32 + 6.0,
            &TextStyle::new(LABEL_PX as f32, INK).anchored(Anchor::TopCenter),
        );
    }
    let step = nice_ticks(0.0, y_max, 5).get(1).copied().unwrap_or(1.0) / 10.0;
    for &(x0, x1, y, v) in &bars {
        let s = if v.is_finite() {
            format_tick(v, step.max(0.1))
        } else {
            "n/a".to_string()
        };
        let size = 12.0f32
            .min(((x1 - x0) as f32 / text_size(&s, 12.0).0.max(1.0)) * 12.0)
            .max(9.0);
        draw_text(
            &mut img,
            &s,
            (x0 + x1) as f32 / 2.0,
            y as f32 - 3.0,
            &TextStyle::new(size, INK).anchored(Anchor::BottomCenter),
        );
    }
    draw_text(
        &mut img,
        &chart.title,
        width_px as f32 / 2.0,
        10.0,
        &TextStyle::new(TITLE_PX as f32, INK).anchored(Anchor::TopCenter),
    );
    if chart.series.len() > 1 {
        // One-line legend between the title and the plot.
        let widths: Vec<f32> = chart
            .series
            .iter()
            .map(|s| text_size(&s.label, LEGEND_PX).0 + 40.0)
            .collect();
        let total: f32 = widths.iter().sum();
        let mut x = (width_px as f32 - total).max(0.0) / 2.0;
        let y = legend_y as f32 + legend_h as f32 / 2.0;
        for (k, (s, w)) in chart.series.iter().zip(&widths).enumerate() {
            img.fill_rect(x as i64, (y - 6.0) as i64, 18, 12, palette(k));
            draw_text(
                &mut img,
                &s.label,
                x + 24.0,
                y,
                &TextStyle::new(LEGEND_PX, INK).anchored(Anchor::CenterLeft),
            );
            x += w;
        }
    }
    Ok(img)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view() -> TopView {
        TopView {
            room_min_xy_m: [0.0, -4.0],
            room_max_xy_m: [20.0, 4.0],
            trunks: vec![
                Disc {
                    center_xy_m: [10.0, 0.0],
                    radius_m: 0.5,
                },
                Disc {
                    center_xy_m: [5.0, 2.0],
                    radius_m: 0.2,
                },
            ],
            start_xy_m: [1.0, 0.0],
            goal_xy_m: [19.0, 0.0],
            goal_radius_m: 0.8,
            paths: vec![
                PathLine {
                    label: "defocus".into(),
                    colour: palette(0),
                    points_xy_m: vec![[1.0, 0.0], [9.0, -1.5], [19.0, 0.0]],
                    collision_xy_m: None,
                },
                PathLine {
                    label: "pinhole".into(),
                    colour: palette(1),
                    points_xy_m: vec![[1.0, 0.0], [4.8, 1.9]],
                    collision_xy_m: Some([4.8, 1.9]),
                },
            ],
        }
    }

    #[test]
    fn top_view_equal_aspect_and_disc_to_scale() {
        let v = view();
        let (w, h) = (900, 420);
        let m = top_view_mapping(&v, w, h).unwrap_or_else(|e| panic!("{e}"));
        let img = plot_top_view(&v, w, h).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((img.width, img.height), (w, h));
        // Equal aspect: 1 m is the same number of pixels along x and y.
        let (a, b, c) = (
            m.to_px([0.0, 0.0]),
            m.to_px([1.0, 0.0]),
            m.to_px([0.0, 1.0]),
        );
        assert!(((b.0 - a.0) - (a.1 - c.1)).abs() < 1e-3);
        // The big trunk (r = 0.5 m) is a disc of r·s px: measure it along a row and a column
        // at a height where no path crosses.
        let (cx, cy) = m.to_px([10.0, 0.0]);
        // Coverage-weighted trunk pixels: the antialiased rim counts by how much trunk it shows.
        // The rim blends the edge colour (green 62) over a light background (green 225–255);
        // the fill blends onto the edge; anything at least as dark as the fill is trunk.
        let trunkness = |x: usize, y: usize| -> f64 {
            let g = f64::from(img.get(x, y).unwrap_or_default()[1]);
            if g <= f64::from(TRUNK[1]) {
                1.0
            } else {
                ((240.0 - g) / (240.0 - f64::from(TRUNK_EDGE[1]))).clamp(0.0, 1.0)
            }
        };
        let r_px = 0.5 * m.px_per_m;
        assert!(r_px > 10.0, "{r_px}");
        for off in [-4i64, 0, 5] {
            let row = (cy.floor() as i64 + off) as usize;
            let col = (cx.floor() as i64 + off) as usize;
            let dy = (row as f64 + 0.5 - f64::from(cy)).abs();
            let dx = (col as f64 + 0.5 - f64::from(cx)).abs();
            let chord = |d: f64| 2.0 * (r_px * r_px - d * d).sqrt();
            let reach = r_px.ceil() as usize + 3;
            let wx: f64 = (cx as usize - reach..cx as usize + reach)
                .map(|x| trunkness(x, row))
                .sum();
            let hy: f64 = (cy as usize - reach..cy as usize + reach)
                .map(|y| trunkness(col, y))
                .sum();
            assert!(
                (wx - chord(dy)).abs() <= 1.0,
                "row {row}: {wx} px vs {}",
                chord(dy)
            );
            assert!(
                (hy - chord(dx)).abs() <= 1.0,
                "column {col}: {hy} px vs {}",
                chord(dx)
            );
        }
        // Start marker where it should be.
        let st = m.to_px([1.0, 0.0]);
        assert_eq!(img.get(st.0 as usize, st.1 as usize), Some(START));
        // The collision × is red-ish path colour with black halo centred at the collision point.
        let cc = m.to_px([4.8, 1.9]);
        let px = img.get(cc.0 as usize, cc.1 as usize).unwrap_or_default();
        assert_eq!(px, palette(1), "collision centre");
        // Walls drawn: the room's left edge is dark grey.
        let left = m.to_px([0.0, 3.0]);
        let p = img
            .get(left.0 as usize, left.1 as usize)
            .unwrap_or_default();
        assert!(p[0] < 150, "wall at {left:?}: {p:?}");
    }

    #[test]
    fn top_view_rejects_bad_input() {
        let mut v = view();
        v.paths[1].points_xy_m[1] = [f64::NAN, 0.0];
        let e = plot_top_view(&v, 800, 400)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("paths[1].points_xy_m[1]"), "{e}");
        let mut v = view();
        v.room_max_xy_m = [0.0, 4.0];
        assert!(plot_top_view(&v, 800, 400).is_err());
        assert!(plot_top_view(&view(), 10, 10).is_err());
    }

    #[test]
    fn line_plot_draws_series_colours() {
        let plot = LinePlot {
            title: "SR vs N".into(),
            x_label: "f-number N".into(),
            y_label: "success rate (%)".into(),
            series: vec![Series {
                label: "defocus".into(),
                points: vec![[1.4, 90.0], [2.8, 70.0], [22.0, 20.0]],
            }],
            log_x: true,
        };
        let img = plot_lines(&plot, 640, 400).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!((img.width, img.height), (640, 400));
        let n = img.data.chunks(3).filter(|c| *c == palette(0)).count();
        assert!(n > 200, "series pixels: {n}");
        let mut bad = plot.clone();
        bad.series[0].points[0][0] = 0.0;
        let e = plot_lines(&bad, 640, 400)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("series[0].points[0]"), "{e}");
    }

    #[test]
    fn bars_heights_are_proportional() {
        let chart = BarChart {
            title: "SR by density".into(),
            x_label: "density".into(),
            y_label: "SR (%)".into(),
            categories: vec!["sparse".into(), "dense".into()],
            series: vec![
                BarSeries {
                    label: "defocus".into(),
                    values: vec![100.0, 50.0],
                },
                BarSeries {
                    label: "flow".into(),
                    values: vec![25.0, f64::NAN],
                },
            ],
            y_max: Some(100.0),
        };
        let img = plot_bars(&chart, 600, 400).unwrap_or_else(|e| panic!("{e}"));
        let col_height = |colour: Rgb| -> Vec<usize> {
            // Longest vertical run of the colour per column (the legend swatch is short).
            (0..img.width)
                .map(|x| {
                    let (mut best, mut run) = (0, 0);
                    for y in 0..img.height {
                        run = if img.get(x, y) == Some(colour) {
                            run + 1
                        } else {
                            0
                        };
                        best = best.max(run);
                    }
                    best
                })
                .collect()
        };
        let h0 = col_height(palette(0));
        let tall = h0.iter().copied().max().unwrap_or(0);
        // Second category's defocus bar is half the first's.
        let (first, second): (Vec<usize>, Vec<usize>) = (h0[..300].to_vec(), h0[300..].to_vec());
        let (a, b) = (
            first.iter().max().copied().unwrap_or(0),
            second.iter().max().copied().unwrap_or(0),
        );
        assert!(
            tall > 100 && (a as f64 / b as f64 - 2.0).abs() < 0.05,
            "{a} {b}"
        );
        let c = col_height(palette(1))[..300]
            .iter()
            .max()
            .copied()
            .unwrap_or(0);
        assert!((a as f64 / c as f64 - 4.0).abs() < 0.15, "{a} {c}");
        let mut bad = chart.clone();
        bad.series[1].values.pop();
        assert!(plot_bars(&bad, 600, 400).is_err());
    }
}
