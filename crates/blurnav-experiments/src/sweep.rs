//! Sweeps of one design parameter (the paper's Fig. 2 and Remarks 2–4):
//! the same pose seen at each value (rendered | events | sharpness), the
//! foreground/background sharpness ratio, and the success rate.

use std::fmt;
use std::fmt::Write as _;
use std::path::Path;
use std::str::FromStr;

use blurnav_core::stats::{Interval, wilson_95};
use blurnav_core::{CameraPose, DVec3, Image};
use blurnav_eval::{
    BlurnavConfig, EvalError, EventSource, MapSource, Method, Snapshot, WindowMotion, WindowStart,
};
use blurnav_render::{DofMode, Frame, Renderer};
use blurnav_scene::{Scene, Trunk};
use blurnav_viz::{
    Colormap, HeatMap, LinePlot, Panel, RgbImage, Series, VizError, apply_colormap, compose_grid,
    event_frame_to_rgb, plot_heatmap, plot_lines, tone_map_luminance,
};
use serde::{Deserialize, Serialize};

use crate::bench::TrialRow;
use crate::error::ExperimentError;
use crate::files::{create_dir, save_figure, write_text};
use crate::metrics::success_rate_pct;
use crate::trialset::Density;

/// The focal length the paper's Z_f = 1.5 m goes with (Remark 4 scales
/// Z_f with f), metres.
pub const REFERENCE_FOCAL_LENGTH_M: f64 = 0.035;

/// A design parameter to sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SweepParam {
    /// f-number N of the defocus lens (dimensionless).
    Aperture,
    /// Focus distance Z_f, metres.
    Focus,
    /// Focal length f, millimetres, with Z_f scaled as `1.5 m · f / 35 mm`
    /// (Remark 4) and the sensor unchanged.
    FocalLength,
    /// Event window ΔT, microseconds (Remarks 2–3).
    Window,
    /// Forward speed, m/s (Remark 2).
    Speed,
    /// Background activity, events per pixel per second (Remark 3's noise
    /// floor): the configured sensor's shot noise and leak scaled together
    /// to this total, keeping their ON/OFF split; hot pixels unchanged.
    Noise,
}

impl SweepParam {
    /// Every parameter.
    pub const ALL: [SweepParam; 6] = [
        SweepParam::Aperture,
        SweepParam::Focus,
        SweepParam::FocalLength,
        SweepParam::Window,
        SweepParam::Speed,
        SweepParam::Noise,
    ];

    /// Name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SweepParam::Aperture => "aperture",
            SweepParam::Focus => "focus",
            SweepParam::FocalLength => "focal-length",
            SweepParam::Window => "window",
            SweepParam::Speed => "speed",
            SweepParam::Noise => "noise",
        }
    }

    /// Axis label with unit.
    pub fn axis_label(self) -> &'static str {
        match self {
            SweepParam::Aperture => "f-number N",
            SweepParam::Focus => "focus distance Z_f (m)",
            SweepParam::FocalLength => "focal length f (mm), Z_f scaled",
            SweepParam::Window => "event window ΔT (µs)",
            SweepParam::Speed => "forward speed (m/s)",
            SweepParam::Noise => "background activity (Hz per pixel)",
        }
    }

    /// The paper's value (the default configuration's).
    pub fn default_values(self) -> Vec<f64> {
        match self {
            SweepParam::Aperture => vec![1.4, 1.6, 2.8, 5.6, 11.0, 22.0],
            SweepParam::Focus => vec![0.75, 1.0, 1.5, 2.0, 3.0],
            SweepParam::FocalLength => vec![16.0, 25.0, 35.0, 50.0],
            SweepParam::Window => vec![250.0, 500.0, 1000.0, 2000.0, 5000.0],
            SweepParam::Speed => vec![0.5, 1.0, 1.5, 2.0, 3.0],
            // From a tenth of the DVXplorer's measured 0.043 Hz to v2e's
            // `noisy` 5 Hz and beyond.
            SweepParam::Noise => vec![0.0, 0.01, 0.1, 1.0, 5.0, 20.0],
        }
    }

    /// `config` with this parameter set to `value` (validated).
    pub fn apply(
        self,
        config: &BlurnavConfig,
        value: f64,
    ) -> Result<BlurnavConfig, ExperimentError> {
        let mut c = config.clone();
        match self {
            SweepParam::Aperture => c.camera.f_number = value,
            SweepParam::Focus => c.camera.focus_distance_m = value,
            SweepParam::FocalLength => {
                let f_m = value * 1e-3;
                c.camera.focal_length_m = f_m;
                c.camera.focus_distance_m =
                    config.camera.focus_distance_m * f_m / REFERENCE_FOCAL_LENGTH_M;
            }
            SweepParam::Window => {
                if !(value.is_finite() && value >= 1.0) {
                    return Err(ExperimentError::Parse {
                        what: "window value",
                        text: value.to_string(),
                        reason: "must be at least 1 µs".to_owned(),
                    });
                }
                c.perception.slicer.window_us = value.round() as i64;
            }
            SweepParam::Speed => {
                c.perception.policy.forward_speed_mps = value;
                // Let the flight controller reach the commanded speed.
                c.flight.max_speed_mps = c.flight.max_speed_mps.max(1.5 * value);
            }
            SweepParam::Noise => {
                if !(value.is_finite() && value >= 0.0) {
                    return Err(ExperimentError::Parse {
                        what: "noise value",
                        text: value.to_string(),
                        reason: "must be a rate ≥ 0 Hz".to_owned(),
                    });
                }
                let n = &mut c.esim.noise;
                let total = n.shot_rate_hz + n.leak_rate_hz;
                // A noise-free sensor has no split to keep: all shot noise.
                let (shot, leak) = if total > 0.0 {
                    (n.shot_rate_hz / total, n.leak_rate_hz / total)
                } else {
                    (1.0, 0.0)
                };
                n.shot_rate_hz = value * shot;
                n.leak_rate_hz = value * leak;
            }
        }
        c.validate()?;
        Ok(c)
    }
}

impl fmt::Display for SweepParam {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SweepParam {
    type Err = ExperimentError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SweepParam::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| ExperimentError::Parse {
                what: "sweep parameter",
                text: s.to_owned(),
                reason: "known: aperture, focus, focal-length, window, speed, noise".to_owned(),
            })
    }
}

/// Depth below which a pixel counts as foreground (the near trunk of the
/// figure scene, whose surface is ~1.35–1.5 m away), metres.
pub const FOREGROUND_MAX_DEPTH_M: f32 = 2.0;
/// Depth beyond which a pixel counts as background, metres.
pub const BACKGROUND_MIN_DEPTH_M: f32 = 6.0;

/// The scene of the figure: the configured room with three trunks ahead
/// of the camera at (2, 5): near (surface ~1.35 m, a little left), middle
/// (~3.8 m, right) and far (~7.8 m, left); walls beyond.
pub fn figure_scene(config: &BlurnavConfig) -> (Scene, CameraPose) {
    let mut scene = Scene::empty_room(&config.scene, 7);
    scene.trunks.push(Trunk::new([3.5, 5.35], 0.15));
    scene.trunks.push(Trunk::new([6.0, 4.1], 0.2));
    scene.trunks.push(Trunk::new([10.0, 6.2], 0.25));
    let pose = CameraPose::level(DVec3::new(2.0, 5.0, config.flight.altitude_m), 0.0);
    (scene, pose)
}

/// One value of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepPoint {
    /// The parameter's value.
    pub value: f64,
    /// Mean sharpness over foreground windows (depth < 2 m), averaged over
    /// the figure's windows.
    pub foreground_sharpness: f64,
    /// Mean sharpness over background windows (depth > 6 m).
    pub background_sharpness: f64,
    /// `foreground / background`; `None` when the background is exactly 0.
    pub sharpness_ratio: Option<f64>,
    /// Mean events per figure window.
    pub events_per_window: f64,
    /// Success rate of the grid's first method at its first density, %.
    pub success_rate_pct: f64,
    /// Trials flown per value and cell.
    pub trials: usize,
    /// Every method × density flown at this value.
    pub cells: Vec<SuccessCell>,
}

/// One method at one density at one value of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SuccessCell {
    /// Method flown.
    pub method: Method,
    /// Trunk density.
    pub density: Density,
    /// Trials that reached the goal.
    pub successes: usize,
    /// Trials flown.
    pub trials: usize,
    /// Success rate, %.
    pub success_rate_pct: f64,
    /// Wilson 95 % interval of the success rate, %.
    pub success_rate_ci_pct: Interval,
}

/// The methods and densities a sweep flies at every value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepGrid {
    /// Methods, each on the same trials.
    pub methods: Vec<Method>,
    /// Densities.
    pub densities: Vec<Density>,
}

impl Default for SweepGrid {
    /// Defocus at medium density.
    fn default() -> Self {
        Self {
            methods: vec![Method::Defocus],
            densities: vec![Density::Medium],
        }
    }
}

/// What a sweep produced.
#[derive(Debug, Clone)]
pub struct SweepResult {
    /// The parameter.
    pub param: SweepParam,
    /// One point per value.
    pub points: Vec<SweepPoint>,
    /// Fig. 2: one row per value, columns rendered | events | sharpness.
    pub grid: RgbImage,
    /// Trials that failed with an error (not counted in the success rates).
    pub errors: Vec<SweepFailure>,
}

/// A trial of a sweep that failed with an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepFailure {
    /// The parameter's value.
    pub value: f64,
    /// The method flown.
    pub method: Method,
    /// The trunk density.
    pub density: Density,
    /// Trial index in the set.
    pub trial: usize,
    /// The error, with its causes.
    pub error: String,
}

/// Windows averaged per value for the sharpness ratio (each starts from a
/// different random steady-state phase).
pub const FIGURE_WINDOWS: u64 = 8;

/// The emulator seed of the figure's windows.
const FIGURE_SEED: u64 = 11;

/// Simulated time between the figure's windows, µs (they are independent:
/// each starts from its own random phase).
const FIGURE_WINDOW_SPACING_US: i64 = 50_000;

impl SweepGrid {
    /// At least one method and one density.
    ///
    /// # Errors
    ///
    /// [`ExperimentError::Parse`] naming the empty list.
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if self.methods.is_empty() || self.densities.is_empty() {
            return Err(ExperimentError::Parse {
                what: "sweep grid",
                text: format!("{self:?}"),
                reason: "needs at least one method and one density".to_owned(),
            });
        }
        Ok(())
    }

    /// Every (density, method) pair, densities outer: the order of a
    /// point's cells.
    pub fn pairs(&self) -> impl Iterator<Item = (Density, Method)> + '_ {
        self.densities
            .iter()
            .flat_map(|&d| self.methods.iter().map(move |&m| (d, m)))
    }
}

/// The result of a sweep from its flown rows (one list per value, in the
/// values' order, every method and density of `grid` mixed) and failures:
/// the figure's look at each value and the success rate of each cell.
pub(crate) fn assemble_sweep(
    config: &BlurnavConfig,
    param: SweepParam,
    values: &[f64],
    grid: &SweepGrid,
    rows_per_value: &[Vec<TrialRow>],
    errors: Vec<SweepFailure>,
) -> Result<SweepResult, ExperimentError> {
    grid.validate()?;
    let mut points = Vec::with_capacity(values.len());
    let mut rows = Vec::with_capacity(values.len());
    let mut labels = Vec::with_capacity(values.len());
    for (&value, flown) in values.iter().zip(rows_per_value) {
        let c = param.apply(config, value)?;
        let look = look_at_figure_scene(&c)?;
        rows.push(look.panels);
        labels.push(format!("{} = {value}", param.name()));
        let cells = grid_success(grid, flown);
        let (fg, bg) = (look.foreground_sharpness, look.background_sharpness);
        points.push(SweepPoint {
            value,
            foreground_sharpness: fg,
            background_sharpness: bg,
            sharpness_ratio: (bg > 0.0).then(|| fg / bg),
            events_per_window: look.events_per_window,
            success_rate_pct: cells[0].success_rate_pct,
            trials: cells[0].trials,
            cells,
        });
    }
    let grid = compose_grid(
        &rows,
        &labels,
        &["rendered", "events (1 window)", "sharpness"],
    );
    Ok(SweepResult {
        param,
        points,
        grid,
        errors,
    })
}

/// What the defocus method sees of the figure scene at one value.
struct FigureLook {
    foreground_sharpness: f64,
    background_sharpness: f64,
    events_per_window: f64,
    /// rendered | events | sharpness of the first window.
    panels: Vec<Panel>,
}

/// The figure scene through `c`'s lens over [`FIGURE_WINDOWS`] windows:
/// sharpness averaged over the foreground and background cells, events
/// per window, and the first window's pictures.
fn look_at_figure_scene(c: &BlurnavConfig) -> Result<FigureLook, ExperimentError> {
    let (scene, pose) = figure_scene(c);
    let depth_m = pinhole_depth(c, &scene, &pose)?;
    // The figure looks at one pose: each window starts from a random
    // steady-state phase (what a pixel moving at this speed holds),
    // whatever `trial.window_start` the trials use.
    let mut figure_config = c.clone();
    figure_config.trial.window_start = WindowStart::RandomPhase;
    let lens = c.camera.clone();
    let mut source = EventSource::new(&figure_config, Method::Defocus, lens, FIGURE_SEED)?;
    let (mut fg_sum, mut bg_sum, mut events) = (0.0, 0.0, 0usize);
    let mut panels = Vec::new();
    for k in 0..FIGURE_WINDOWS {
        let motion = WindowMotion {
            pose,
            velocity_mps: DVec3::new(c.perception.policy.forward_speed_mps, 0.0, 0.0),
            yaw_rate_rad_s: 0.0,
            t_start_us: k as i64 * FIGURE_WINDOW_SPACING_US,
            window_us: c.perception.slicer.window_us,
            window_index: k,
            since_previous: blurnav_focus::EgoMotion::default(),
        };
        let obs = source.observe(&scene, &motion, (0.0, 0.0))?;
        events += obs.events_in_window;
        let snap = source.snapshot();
        if let Some(map) = snap.map {
            let (fg, bg) = split_means(map, &depth_m);
            fg_sum += fg;
            bg_sum += bg;
        }
        if k == 0 {
            panels = window_panels(&snap, obs.events_in_window);
        }
    }
    let n = FIGURE_WINDOWS as f64;
    Ok(FigureLook {
        foreground_sharpness: fg_sum / n,
        background_sharpness: bg_sum / n,
        events_per_window: events as f64 / n,
        panels,
    })
}

/// Depth of the figure scene from `pose`, for the foreground/background
/// split (a pinhole render: depth does not depend on the aperture).
fn pinhole_depth(
    c: &BlurnavConfig,
    scene: &Scene,
    pose: &CameraPose,
) -> Result<Image<f32>, ExperimentError> {
    let lens = &c.camera;
    let mut renderer = Renderer::new(lens, &c.render).map_err(EvalError::from)?;
    renderer.set_dof_mode(DofMode::Pinhole);
    let mut frame = Frame::new(lens.width_px as usize, lens.height_px as usize);
    renderer
        .render(scene, pose, &mut frame)
        .map_err(EvalError::from)?;
    Ok(frame.depth_m)
}

/// rendered | events (with their count) | sharpness, as the grid's row.
fn window_panels(snap: &Snapshot<'_>, events_in_window: usize) -> Vec<Panel> {
    let mut panels = Vec::new();
    if let Some(l) = snap.luminance {
        panels.push(Panel::new("", tone_map_luminance(l)));
    }
    if let Some(e) = snap.event_frame {
        panels.push(Panel::new(
            format!("{events_in_window} events"),
            event_frame_to_rgb(e),
        ));
    }
    if let Some(m) = snap.map {
        panels.push(Panel::new("", apply_colormap(m, Colormap::Inferno, None)));
    }
    panels
}

/// The success rate of every method × density of `grid` over the rows
/// flown at one value, densities outer.
fn grid_success(grid: &SweepGrid, flown: &[TrialRow]) -> Vec<SuccessCell> {
    grid.pairs()
        .map(|(density, method)| {
            let rows: Vec<&TrialRow> = flown
                .iter()
                .filter(|r| r.method == method && r.density == density)
                .collect();
            let successes = rows.iter().filter(|r| r.success).count();
            SuccessCell {
                method,
                density,
                successes,
                trials: rows.len(),
                success_rate_pct: success_rate_pct(&rows),
                success_rate_ci_pct: wilson_95(successes as u64, rows.len() as u64).scaled(100.0),
            }
        })
        .collect()
}

/// Mean of `map` over its foreground and background cells, each cell
/// classified by the depth at its centre on the sensor (cells spread
/// evenly over the sensor).
fn split_means(map: &Image<f32>, depth_m: &Image<f32>) -> (f64, f64) {
    let (mut fg, mut nf, mut bg, mut nb) = (0.0, 0usize, 0.0, 0usize);
    if map.width == 0 || map.height == 0 {
        return (0.0, 0.0);
    }
    for j in 0..map.height {
        let y = ((j as f64 + 0.5) * depth_m.height as f64 / map.height as f64) as usize;
        for i in 0..map.width {
            let x = ((i as f64 + 0.5) * depth_m.width as f64 / map.width as f64) as usize;
            let (Some(&z), Some(&v)) = (
                depth_m.data.get(y * depth_m.width + x),
                map.data.get(j * map.width + i),
            ) else {
                continue;
            };
            if z < FOREGROUND_MAX_DEPTH_M {
                fg += f64::from(v);
                nf += 1;
            } else if z > BACKGROUND_MIN_DEPTH_M {
                bg += f64::from(v);
                nb += 1;
            }
        }
    }
    let mean = |s: f64, n: usize| if n > 0 { s / n as f64 } else { 0.0 };
    (mean(fg, nf), mean(bg, nb))
}

/// Pixel size of each sweep plot.
pub const SWEEP_PLOT_PX: (usize, usize) = (800, 500);

/// SR vs the parameter and the foreground/background sharpness ratio vs
/// the parameter, as two line plots.
pub fn sweep_plots(result: &SweepResult) -> Result<(RgbImage, RgbImage), ExperimentError> {
    let sr = sr_plot(result).map_err(viz_error("sr.png"))?;
    let ratio = sweep_plot(
        result,
        format!("Foreground / background sharpness vs {}", result.param),
        "sharpness ratio (near trunk / far)",
        "fg/bg",
        |p| p.sharpness_ratio.unwrap_or(f64::NAN),
    )
    .map_err(viz_error("sharpness_ratio.png"))?;
    Ok((sr, ratio))
}

/// One quantity of the sweep's points against the swept value (a log axis
/// for the aperture and the window, which span decades).
fn sweep_plot(
    result: &SweepResult,
    title: String,
    y_label: &str,
    series_label: &str,
    y: impl Fn(&SweepPoint) -> f64,
) -> Result<RgbImage, VizError> {
    let log_x = matches!(result.param, SweepParam::Aperture | SweepParam::Window);
    let (w, h) = SWEEP_PLOT_PX;
    plot_lines(
        &LinePlot {
            title,
            x_label: result.param.axis_label().to_owned(),
            y_label: y_label.to_owned(),
            series: vec![Series {
                label: series_label.to_owned(),
                points: result.points.iter().map(|p| [p.value, y(p)]).collect(),
                ..Default::default()
            }],
            log_x,
        },
        w,
        h,
    )
}

/// Success rate vs the value, one line per method × density (the Wilson
/// 95 % intervals are in `cells.csv` and on the heat maps).
fn sr_plot(result: &SweepResult) -> Result<RgbImage, VizError> {
    let log_x = matches!(result.param, SweepParam::Aperture | SweepParam::Window);
    let keys: Vec<(Method, Density)> = result
        .points
        .first()
        .map(|p| p.cells.iter().map(|c| (c.method, c.density)).collect())
        .unwrap_or_default();
    let several_densities = keys.iter().any(|k| k.1 != keys[0].1);
    let mut series = Vec::new();
    for &(method, density) in &keys {
        let label = if several_densities {
            format!("{method} {density}")
        } else {
            method.to_string()
        };
        let cells: Vec<(f64, &SuccessCell)> = result
            .points
            .iter()
            .filter_map(|p| {
                p.cells
                    .iter()
                    .find(|c| c.method == method && c.density == density)
                    .map(|c| (p.value, c))
            })
            .collect();
        series.push(Series {
            label,
            points: cells
                .iter()
                .map(|&(x, c)| [x, c.success_rate_pct])
                .collect(),
            intervals: cells
                .iter()
                .map(|(_, c)| [c.success_rate_ci_pct.lo, c.success_rate_ci_pct.hi])
                .collect(),
        });
    }
    let (w, h) = SWEEP_PLOT_PX;
    let what = keys
        .first()
        .map_or("defocus".to_owned(), |k| k.0.to_string());
    plot_lines(
        &LinePlot {
            title: if keys.len() > 1 {
                format!("Success rate vs {} (Wilson 95 %)", result.param)
            } else {
                format!("{what} success rate vs {} (Wilson 95 %)", result.param)
            },
            x_label: result.param.axis_label().to_owned(),
            y_label: "success rate (%)".to_owned(),
            series,
            // Noise rates span decades, but 0 (a noise-free sensor) has no
            // place on a log axis.
            log_x: log_x
                || (result.param == SweepParam::Noise
                    && result.points.iter().all(|p| p.value > 0.0)),
        },
        w,
        h,
    )
}

/// Pixel size of a sweep heat map.
pub const HEATMAP_PX: (usize, usize) = (900, 420);

/// One method's success rate over density (rows) × the swept value
/// (columns), each cell with its Wilson 95 % interval; `None` when the
/// sweep flew one density only.
pub fn sweep_heatmap(
    result: &SweepResult,
    method: Method,
) -> Result<Option<RgbImage>, ExperimentError> {
    let mut densities: Vec<Density> = Vec::new();
    for p in &result.points {
        for c in p.cells.iter().filter(|c| c.method == method) {
            if !densities.contains(&c.density) {
                densities.push(c.density);
            }
        }
    }
    if densities.len() < 2 {
        return Ok(None);
    }
    let cell = |d: Density, p: &SweepPoint| {
        p.cells
            .iter()
            .find(|c| c.method == method && c.density == d)
            .cloned()
    };
    let map = HeatMap {
        title: format!("{method} success rate (%) over {} × density", result.param),
        row_label: "trunk density (per 100 m²)".to_owned(),
        column_label: result.param.axis_label().to_owned(),
        rows: densities
            .iter()
            .map(|d| format!("{d} ({})", d.per_100m2()))
            .collect(),
        columns: result.points.iter().map(|p| p.value.to_string()).collect(),
        values: densities
            .iter()
            .map(|&d| {
                result
                    .points
                    .iter()
                    .map(|p| cell(d, p).map_or(f64::NAN, |c| c.success_rate_pct))
                    .collect()
            })
            .collect(),
        notes: densities
            .iter()
            .map(|&d| {
                result
                    .points
                    .iter()
                    .map(|p| {
                        cell(d, p).map_or(String::new(), |c| {
                            let ci = c.success_rate_ci_pct;
                            format!("[{:.0}, {:.0}]", ci.lo, ci.hi)
                        })
                    })
                    .collect()
            })
            .collect(),
        range: (0.0, 100.0),
    };
    let (w, h) = HEATMAP_PX;
    plot_heatmap(&map, w, h)
        .map(Some)
        .map_err(viz_error(&format!("heatmap_{method}.png")))
}

fn viz_error(figure: &str) -> impl FnOnce(VizError) -> ExperimentError {
    let figure = figure.to_owned();
    move |source| ExperimentError::Viz { figure, source }
}

/// `sweep.csv`: one line per value.
pub fn sweep_csv(result: &SweepResult) -> String {
    let mut csv = String::from(
        "value,foreground_sharpness,background_sharpness,sharpness_ratio,events_per_window,success_rate_pct,trials\n",
    );
    for p in &result.points {
        // Writing to a String cannot fail.
        let _ = writeln!(
            csv,
            "{},{:.6},{:.6},{},{:.1},{:.1},{}",
            p.value,
            p.foreground_sharpness,
            p.background_sharpness,
            p.sharpness_ratio
                .map_or(String::new(), |r| format!("{r:.4}")),
            p.events_per_window,
            p.success_rate_pct,
            p.trials
        );
    }
    csv
}

/// `cells.csv`: one line per value × method × density, with the Wilson
/// 95 % interval.
pub fn sweep_cells_csv(result: &SweepResult) -> String {
    let mut csv = String::from(
        "value,method,density,successes,trials,success_rate_pct,sr_ci_lo_pct,sr_ci_hi_pct\n",
    );
    for p in &result.points {
        for c in &p.cells {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{:.1},{:.1},{:.1}",
                p.value,
                c.method,
                c.density,
                c.successes,
                c.trials,
                c.success_rate_pct,
                c.success_rate_ci_pct.lo,
                c.success_rate_ci_pct.hi
            );
        }
    }
    csv
}

/// Write every output of a sweep into `out_dir` (created if missing):
/// `grid.png` (Fig. 2), `sr.png`, `sharpness_ratio.png`, `sweep.csv`,
/// `cells.csv` (every method × density with its Wilson interval),
/// `heatmap_<method>.png` per method when several densities were flown,
/// and `sweep.json` (with the trials that failed, if any). Returns
/// `sweep.csv`'s text.
///
/// # Errors
///
/// A file that cannot be written or a figure that cannot be drawn, named.
pub fn write_sweep_report(
    out_dir: impl AsRef<Path>,
    result: &SweepResult,
) -> Result<String, ExperimentError> {
    let out_dir = out_dir.as_ref();
    create_dir(out_dir)?;
    // The numbers first: a figure that cannot be drawn loses no data.
    let csv = sweep_csv(result);
    write_text(&out_dir.join("sweep.csv"), &csv)?;
    write_text(&out_dir.join("cells.csv"), &sweep_cells_csv(result))?;
    save_figure(&out_dir.join("grid.png"), &result.grid)?;
    let (sr, ratio) = sweep_plots(result)?;
    save_figure(&out_dir.join("sr.png"), &sr)?;
    save_figure(&out_dir.join("sharpness_ratio.png"), &ratio)?;
    let mut methods: Vec<Method> = Vec::new();
    for c in result.points.iter().flat_map(|p| &p.cells) {
        if !methods.contains(&c.method) {
            methods.push(c.method);
        }
    }
    for m in methods {
        if let Some(img) = sweep_heatmap(result, m)? {
            save_figure(&out_dir.join(format!("heatmap_{m}.png")), &img)?;
        }
    }
    let json_error = |e: serde_json::Error| ExperimentError::Json {
        what: "sweep.json",
        message: e.to_string(),
    };
    // Through JSON values, whose object keys are sorted: each point's
    // fields appear in alphabetical order.
    let mut value = serde_json::Map::new();
    value.insert(
        "param".to_owned(),
        serde_json::to_value(result.param).map_err(json_error)?,
    );
    value.insert(
        "points".to_owned(),
        serde_json::to_value(&result.points).map_err(json_error)?,
    );
    if !result.errors.is_empty() {
        value.insert(
            "errors".to_owned(),
            serde_json::to_value(&result.errors).map_err(json_error)?,
        );
    }
    let json = serde_json::to_string_pretty(&value).map_err(json_error)?;
    write_text(&out_dir.join("sweep.json"), &json)?;
    Ok(csv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_parse_and_apply() {
        let c = BlurnavConfig::default();
        for p in SweepParam::ALL {
            assert_eq!(p.name().parse::<SweepParam>().unwrap(), p);
            for v in p.default_values() {
                p.apply(&c, v).unwrap();
            }
        }
        let f = SweepParam::FocalLength.apply(&c, 70.0).unwrap();
        assert!((f.camera.focal_length_m - 0.07).abs() < 1e-12);
        assert!(
            (f.camera.focus_distance_m - 3.0).abs() < 1e-9,
            "Remark 4: Z_f ∝ f"
        );
        assert_eq!(
            SweepParam::Window
                .apply(&c, 500.0)
                .unwrap()
                .perception
                .slicer
                .window_us,
            500
        );
        assert!(SweepParam::Aperture.apply(&c, -1.0).is_err());
        assert!("iso".parse::<SweepParam>().is_err());
        // Noise: shot and leak scaled to the total, their split kept.
        let n0 = c.esim.noise.clone();
        let n = SweepParam::Noise.apply(&c, 2.0).unwrap().esim.noise;
        assert!(
            (n.shot_rate_hz + n.leak_rate_hz - 2.0).abs() < 1e-12,
            "{n:?}"
        );
        let share = n0.shot_rate_hz / (n0.shot_rate_hz + n0.leak_rate_hz);
        assert!((n.shot_rate_hz / 2.0 - share).abs() < 1e-12);
        assert_eq!(n.hot_pixel_fraction, n0.hot_pixel_fraction);
        // From the ideal sensor: all of it shot noise.
        let ideal = BlurnavConfig {
            esim: blurnav_esim::EsimConfig::default(),
            ..BlurnavConfig::default()
        };
        let n = SweepParam::Noise.apply(&ideal, 0.5).unwrap().esim.noise;
        assert_eq!((n.shot_rate_hz, n.leak_rate_hz), (0.5, 0.0));
        assert!(SweepParam::Noise.apply(&c, -0.1).is_err());
    }

    fn point(value: f64, cells: &[(Method, Density, usize)]) -> SweepPoint {
        let cells: Vec<SuccessCell> = cells
            .iter()
            .map(|&(method, density, successes)| SuccessCell {
                method,
                density,
                successes,
                trials: 10,
                success_rate_pct: 10.0 * successes as f64,
                success_rate_ci_pct: wilson_95(successes as u64, 10).scaled(100.0),
            })
            .collect();
        SweepPoint {
            value,
            foreground_sharpness: 1.0,
            background_sharpness: 0.5,
            sharpness_ratio: Some(2.0),
            events_per_window: 100.0,
            success_rate_pct: cells[0].success_rate_pct,
            trials: 10,
            cells,
        }
    }

    #[test]
    fn cells_go_to_csv_and_a_heatmap_per_method() {
        use Density::{Dense, Sparse};
        use Method::{Defocus, EventsPinhole};
        let result = SweepResult {
            param: SweepParam::Speed,
            points: vec![
                point(
                    1.0,
                    &[
                        (Defocus, Sparse, 10),
                        (EventsPinhole, Sparse, 9),
                        (Defocus, Dense, 8),
                        (EventsPinhole, Dense, 5),
                    ],
                ),
                point(
                    2.0,
                    &[
                        (Defocus, Sparse, 9),
                        (EventsPinhole, Sparse, 7),
                        (Defocus, Dense, 6),
                        (EventsPinhole, Dense, 2),
                    ],
                ),
            ],
            grid: RgbImage::new(4, 4, [0, 0, 0]),
            errors: Vec::new(),
        };
        let csv = sweep_cells_csv(&result);
        assert_eq!(csv.lines().count(), 1 + 8);
        // 10 of 10: Wilson 72.2–100 %.
        assert!(
            csv.contains("1,defocus,sparse,10,10,100.0,72.2,100.0"),
            "{csv}"
        );
        assert!(
            csv.contains("2,events-pinhole,dense,2,10,20.0,5.7,51.0"),
            "{csv}"
        );
        let img = sweep_heatmap(&result, Defocus).unwrap().unwrap();
        assert_eq!((img.width, img.height), HEATMAP_PX);
        sweep_plots(&result).unwrap();
        // One density only: no heat map.
        let one = SweepResult {
            points: vec![point(1.0, &[(Defocus, Sparse, 3)])],
            ..result
        };
        assert!(sweep_heatmap(&one, Defocus).unwrap().is_none());
        // A noise sweep from a noise-free sensor still plots (linear axis).
        let noise = SweepResult {
            param: SweepParam::Noise,
            points: vec![
                point(0.0, &[(Defocus, Sparse, 3)]),
                point(5.0, &[(Defocus, Sparse, 2)]),
            ],
            ..one
        };
        sweep_plots(&noise).unwrap();
    }

    #[test]
    fn split_means_follows_depth() {
        let depth = Image::from_vec(4, 2, vec![1.0, 1.0, 9.0, 9.0, 1.0, 1.0, 4.0, 9.0]).unwrap();
        let map = Image::from_vec(2, 1, vec![5.0f32, 1.0]).unwrap();
        // Cell 0 centre → pixel (1, 1): depth 1 (fg); cell 1 → (3, 1): 9 (bg).
        assert_eq!(split_means(&map, &depth), (5.0, 1.0));
    }
}
