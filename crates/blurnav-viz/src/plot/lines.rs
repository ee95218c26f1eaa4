//! Line charts (the sweep's success rate and sharpness ratio against the
//! swept parameter).

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::legend::{Glyph, Legend};
use super::{
    CHART_MARGIN_PX, FONT, TITLE_PX, Y_LABEL_AREA_PX, check_size, data_range, finite2, pad_range,
    palette, require_font, rgbc, style_mesh, tick_label,
};
use crate::VizError;
use crate::compose::{BACKGROUND, INK};
use crate::rgb::RgbImage;

/// An axis range, (low, high).
type Range = (f64, f64);

/// The smallest picture, px.
const MIN_SIZE_PX: (usize, usize) = (200, 150);
/// Height of the band below the plot for x tick labels and description, px.
const X_LABEL_AREA_PX: u32 = 48;
/// Padding of a linear x axis beyond the data, as a fraction of its span.
const X_PAD_FRACTION: f64 = 0.03;
/// Padding of the y axis beyond the data, as a fraction of its span.
const Y_PAD_FRACTION: f64 = 0.05;
/// Padding of a log x axis beyond the data, as a factor.
const LOG_X_PAD_FACTOR: f64 = 1.1;
/// A log axis is labelled at the data's own x values when there are this
/// many distinct ones (f-numbers 1.4, 2.8, 5.6 …, which decade ticks
/// would not show).
const LOG_X_KEY_POINTS: std::ops::RangeInclusive<usize> = 2..=12;
/// Line width of a series, px.
const LINE_PX: u32 = 2;
/// Radius of a point marker, px.
const POINT_PX: u32 = 3;
/// Half the width of an error bar's caps, px.
const CAP_HALF_PX: i32 = 4;
/// Gap between the plotting area's top right corner and the legend, px.
const LEGEND_INSET_PX: f32 = 10.0;

/// One line of a [`LinePlot`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points in drawing order; non-finite points break the line.
    pub points: Vec<[f64; 2]>,
    /// An error bar per point, `(low, high)` in y, in the order of
    /// `points` (a success rate's Wilson interval); empty: none. A
    /// non-finite bound leaves that point without a bar.
    pub intervals: Vec<[f64; 2]>,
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

/// A line chart: title, axis labels, one coloured line with point markers
/// per series, a legend; optional log x axis.
pub fn plot_lines_with(
    plot: &LinePlot,
    opts: &LineOptions,
    width_px: usize,
    height_px: usize,
) -> Result<RgbImage, VizError> {
    require_font(&plot.title)?;
    let size = check_size("line plot", width_px, height_px, MIN_SIZE_PX)?;
    check_log_x(plot)?;
    let (xr, yr) = axis_ranges(plot, opts)?;
    let mut img = RgbImage::new(width_px, height_px, BACKGROUND);
    let area = {
        let root = BitMapBackend::with_buffer(&mut img.data, size).into_drawing_area();
        let area = if plot.log_x {
            let mut xv: Vec<f64> = xs(plot).filter(|x| *x >= xr.0 && *x <= xr.1).collect();
            xv.sort_by(f64::total_cmp);
            xv.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-9);
            if LOG_X_KEY_POINTS.contains(&xv.len()) {
                let x_spec = (xr.0..xr.1).log_scale().with_key_points(xv);
                draw_line_chart(&root, plot, opts, x_spec, yr)?
            } else {
                draw_line_chart(&root, plot, opts, (xr.0..xr.1).log_scale(), yr)?
            }
        } else {
            draw_line_chart(&root, plot, opts, xr.0..xr.1, yr)?
        };
        root.present().map_err(|e| VizError::plot(&plot.title, e))?;
        area
    };
    let legend = series_legend(plot);
    if !legend.entries.is_empty() {
        let (right, top) = area;
        let x = right - legend.column_width() as f32 - LEGEND_INSET_PX;
        legend.draw_column(&mut img, x, top + LEGEND_INSET_PX, f32::INFINITY);
    }
    Ok(img)
}

/// Every finite point's x.
fn xs(plot: &LinePlot) -> impl Iterator<Item = f64> + '_ {
    plot.series
        .iter()
        .flat_map(|s| s.points.iter().filter(|p| finite2(**p)).map(|p| p[0]))
}

/// Every finite point's y, and its error bar's ends.
fn ys(plot: &LinePlot) -> impl Iterator<Item = f64> + '_ {
    plot.series.iter().flat_map(|s| {
        let points = s.points.iter().filter(|p| finite2(**p)).map(|p| p[1]);
        points.chain(error_bars(s).flat_map(|(_, lo, hi)| [lo, hi]))
    })
}

/// A series' error bars to draw, `(x, low, high)`: those whose point and
/// both bounds are finite.
fn error_bars(s: &Series) -> impl Iterator<Item = (f64, f64, f64)> + '_ {
    s.points
        .iter()
        .zip(&s.intervals)
        .filter(|(p, b)| finite2(**p) && finite2(**b))
        .map(|(p, b)| (p[0], b[0].min(b[1]), b[0].max(b[1])))
}

/// On a log axis every finite x must be > 0; the error names the point.
fn check_log_x(plot: &LinePlot) -> Result<(), VizError> {
    if !plot.log_x {
        return Ok(());
    }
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
    Ok(())
}

/// The x and y ranges: the options' where set, else the data's, padded.
fn axis_ranges(plot: &LinePlot, opts: &LineOptions) -> Result<(Range, Range), VizError> {
    let xr = match opts.x_range {
        Some(r) => r,
        None => {
            let r = data_range(xs(plot)).unwrap_or((1.0, 10.0));
            if plot.log_x {
                if r.1 > r.0 {
                    (r.0 / LOG_X_PAD_FACTOR, r.1 * LOG_X_PAD_FACTOR)
                } else {
                    (r.0 / 2.0, r.1 * 2.0)
                }
            } else {
                pad_range(r, X_PAD_FRACTION)
            }
        }
    };
    let yr = opts
        .y_range
        .unwrap_or_else(|| pad_range(data_range(ys(plot)).unwrap_or((0.0, 1.0)), Y_PAD_FRACTION));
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
    Ok((xr, yr))
}

/// One entry per labelled series that has a point to draw.
fn series_legend(plot: &LinePlot) -> Legend {
    let mut legend = Legend::default();
    for (i, s) in plot.series.iter().enumerate() {
        if !s.label.is_empty() && s.points.iter().any(|p| finite2(*p)) {
            legend.push(s.label.clone(), Glyph::Line(palette(i)));
        }
    }
    legend
}

/// Title, axes and series; returns the plotting area's top right corner,
/// px, for the legend.
fn draw_line_chart<'a, X>(
    root: &DrawingArea<BitMapBackend<'a>, Shift>,
    plot: &LinePlot,
    opts: &LineOptions,
    x_spec: X,
    yr: (f64, f64),
) -> Result<(f32, f32), VizError>
where
    X: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
{
    let err = |e| VizError::plot(&plot.title, e);
    let mut chart = ChartBuilder::on(root)
        .caption(&plot.title, (FONT, TITLE_PX).into_font().color(&rgbc(INK)))
        .margin(CHART_MARGIN_PX)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX)
        .build_cartesian_2d(x_spec, yr.0..yr.1)
        .map_err(err)?;
    let mut mesh = chart.configure_mesh();
    style_mesh(&mut mesh, &plot.x_label, &plot.y_label);
    mesh.x_label_formatter(&tick_label).draw().map_err(err)?;
    for (i, s) in plot.series.iter().enumerate() {
        let colour = rgbc(palette(i));
        let style = ShapeStyle {
            color: colour.to_rgba(),
            filled: false,
            stroke_width: LINE_PX,
        };
        for (x, lo, hi) in error_bars(s) {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, lo), (x, hi)],
                    style,
                )))
                .map_err(err)?;
            for y in [lo, hi] {
                let cap = EmptyElement::at((x, y))
                    + PathElement::new(vec![(-CAP_HALF_PX, 0), (CAP_HALF_PX, 0)], style);
                chart.draw_series(std::iter::once(cap)).map_err(err)?;
            }
        }
        // Non-finite points split the line into runs.
        for run in s.points.split(|p| !finite2(*p)).filter(|r| !r.is_empty()) {
            chart
                .draw_series(LineSeries::new(run.iter().map(|p| (p[0], p[1])), style))
                .map_err(err)?;
            if !opts.hide_markers {
                chart
                    .draw_series(
                        run.iter()
                            .map(|p| Circle::new((p[0], p[1]), POINT_PX, colour.filled())),
                    )
                    .map_err(err)?;
            }
        }
    }
    let (x_px, y_px) = chart.plotting_area().get_pixel_range();
    Ok((x_px.end as f32, y_px.start as f32))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_plot_draws_series_colours() {
        let plot = LinePlot {
            title: "SR vs N".into(),
            x_label: "f-number N".into(),
            y_label: "success rate (%)".into(),
            series: vec![Series {
                label: "defocus".into(),
                points: vec![[1.4, 90.0], [2.8, 70.0], [22.0, 20.0]],
                ..Default::default()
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
    fn error_bars_reach_their_bounds() {
        // One point at y = 50 with a bar to 10..90: the bar's colour must
        // appear far above and below the marker, and the y axis must hold
        // the whole bar; without the interval it does not.
        let mut plot = LinePlot {
            title: "SR vs ΔT".into(),
            x_label: "window (µs)".into(),
            y_label: "success rate (%)".into(),
            // No label: the legend's glyph would add the colour elsewhere.
            series: vec![Series {
                label: String::new(),
                points: vec![[1.0, 50.0], [2.0, 50.0]],
                intervals: vec![[10.0, 90.0], [f64::NAN, 60.0]],
            }],
            log_x: false,
        };
        let coloured_rows = |plot: &LinePlot| {
            let img = plot_lines(plot, 400, 300).unwrap_or_else(|e| panic!("{e}"));
            let rows: Vec<usize> = (0..img.height)
                .filter(|&y| {
                    img.data[y * img.width * 3..(y + 1) * img.width * 3]
                        .chunks(3)
                        .any(|c| c == palette(0))
                })
                .collect();
            rows.last().copied().unwrap_or(0) - rows.first().copied().unwrap_or(0)
        };
        let with_bars = coloured_rows(&plot);
        plot.series[0].intervals.clear();
        let without = coloured_rows(&plot);
        assert!(with_bars > 150, "bar spans {with_bars} px rows");
        assert!(without < 20, "a flat line spans {without} px rows");
    }
}
