//! The report of a design: `report.md` (recommendation and why, the
//! closed-loop table, candidates, rejected ones with their binding
//! constraint), `candidates.csv`, `design.json` and two plots.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use blurnav_viz::{LineOptions, LinePlot, Series, plot_lines_with, save_png};
use serde::{Deserialize, Serialize};

use crate::error::DesignError;
use crate::flight::{Flights, fly};
use crate::rank::{Candidate, Optics, Ranking, rank};
use crate::spec::DesignSpec;

/// The files [`write_report`] writes.
pub const DESIGN_FILES: [&str; 5] = [
    "report.md",
    "candidates.csv",
    "design.json",
    "coc.png",
    "sr_vs_score.png",
];

/// Plot size, px.
const PLOT_PX: (usize, usize) = (900, 560);
/// Depth range of the c(Z) plot, m.
const COC_PLOT_Z_M: (f64, f64) = (0.5, 8.0);
/// Highest blur drawn in the c(Z) plot, px (nearer points blur more and
/// would flatten the curves where they matter).
const COC_PLOT_MAX_PX: f64 = 30.0;
/// Feasible candidates listed in the report (all are in the CSV).
const REPORT_TOP: usize = 12;
/// Rejected examples listed per binding constraint in the report.
const REJECTED_EXAMPLES: usize = 3;

/// A whole design: the request, the physics ranking and the flights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Design {
    /// The request.
    pub spec: DesignSpec,
    /// The physics stage.
    pub ranking: Ranking,
    /// The closed-loop stage (`None` when `closed_loop.candidates` is 0).
    pub flights: Option<Flights>,
}

/// Rank the candidates of `spec` and fly the best ones.
///
/// # Errors
///
/// As [`rank`] and [`fly`].
pub fn design(spec: &DesignSpec, progress: &(dyn Fn() + Sync)) -> Result<Design, DesignError> {
    let ranking = rank(spec)?;
    let flights = if spec.closed_loop.candidates > 0 {
        Some(fly(spec, &ranking, progress)?)
    } else {
        None
    };
    Ok(Design {
        spec: spec.clone(),
        ranking,
        flights,
    })
}

/// Every candidate as CSV, feasible ones first in rank order.
pub fn candidates_csv(ranking: &Ranking) -> String {
    let mut out = String::from(
        "rank,feasible,focal_mm,f_number,focus_m,window_ms,reaction_m,fov_deg,view_width_m,\
         band_near_m,band_far_m,coc_far_px,coc_background_px,image_speed_px_ms,smear_px,\
         signal_per_cell,noise_per_cell,sharpness_ratio,score,binding,violations\n",
    );
    for (i, c) in ranking.candidates.iter().enumerate() {
        let p = &c.physics;
        let o = &c.optics;
        let rank = if c.feasible() {
            (i + 1).to_string()
        } else {
            String::new()
        };
        let binding = c.binding().map_or("", |v| v.constraint.name());
        let all: Vec<&str> = c.violations.iter().map(|v| v.constraint.name()).collect();
        let _ = writeln!(
            out,
            "{rank},{},{},{},{},{},{:.4},{:.3},{:.4},{:.4},{:.4},{:.4},{:.4},{:.5},{:.4},{:.3},{:.5},{:.4},{:.5},{binding},{}",
            c.feasible(),
            o.focal_length_mm,
            o.f_number,
            o.focus_distance_m,
            o.window_ms,
            p.reaction_distance_m,
            p.field_of_view_deg,
            p.view_width_m,
            p.band_near_m,
            p.band_far_m,
            p.coc_far_px,
            p.coc_background_px,
            p.image_speed_px_ms,
            p.smear_px,
            p.signal_events_per_cell,
            p.noise_events_per_cell,
            p.sharpness_ratio,
            p.score,
            all.join(";"),
        );
    }
    out
}

fn optics_cell(o: &Optics) -> String {
    format!(
        "{} mm f/{} · Z_f {:.2} m · {} ms",
        o.focal_length_mm, o.f_number, o.focus_distance_m, o.window_ms
    )
}

fn physics_line(c: &Candidate) -> String {
    let p = &c.physics;
    format!(
        "band {:.2}–{} m, c(∞) {:.1} px, background blur {:.1} px, smear {:.2} px, \
         {:.1} signal / {:.2} noise events per cell, ratio {:.2}, score {:.3}",
        p.band_near_m,
        fmt_far(p.band_far_m),
        p.coc_far_px,
        p.coc_background_px,
        p.smear_px,
        p.signal_events_per_cell,
        p.noise_events_per_cell,
        p.sharpness_ratio,
        p.score
    )
}

fn fmt_far(z: f64) -> String {
    if z.is_finite() {
        format!("{z:.2}")
    } else {
        "∞".to_owned()
    }
}

/// The report as Markdown.
pub fn report_markdown(d: &Design) -> String {
    let spec = &d.spec;
    let r = &d.ranking;
    let cam = &r.camera;
    let robot = &spec.robot;
    let best = r.best();
    let mut md = String::new();
    let _ = writeln!(md, "# blurnav design\n");
    let _ = writeln!(
        md,
        "Robot: radius {} m, {} m/s, {} Hz control, reaction {} s, lateral {} m/s² up to {} m/s, \
         avoidance `{:?}`. Camera: `{}` {}×{} px at {} µm ({} noise). Forest: {:.1} trunks/100 m², \
         radii {:.2}–{:.2} m (closed loop: `{}`).\n",
        robot.radius_m,
        robot.speed_m_s,
        robot.control_rate_hz,
        robot.reaction_time_s,
        robot.max_lateral_accel_m_s2,
        robot.max_lateral_speed_m_s,
        robot.avoidance,
        cam.name,
        cam.width_px,
        cam.height_px,
        cam.pixel_pitch_um,
        cam.noise_preset.name(),
        r.forest.trunks_per_100m2,
        r.forest.trunk_radius_range_m[0],
        r.forest.trunk_radius_range_m[1],
        r.forest.level,
    );
    let _ = writeln!(md, "## Recommendation\n");
    let _ = writeln!(md, "**{}**\n", optics_cell(&best.optics));
    let rs = &r.reaction;
    let _ = writeln!(
        md,
        "Why: to clear a trunk dead ahead the robot must move {:.2} m sideways ({:.2} s), after \
         {:.3} s of latency, so it must see obstacles {:.2} m ahead (stopping would take {:.2} m). \
         The nearest focus on the grid at or beyond that, where some lens passes every \
         constraint, is {:.2} m: nearer focus gives a sharper near/far contrast for any lens \
         (Remark 4). There this candidate has the best score: {}.\n",
        rs.offset_m,
        rs.dodge_time_s,
        rs.latency_s,
        rs.required_m,
        rs.stop_m,
        best.optics.focus_distance_m,
        physics_line(best),
    );
    let paper = &r.paper;
    let verdict = match paper.binding() {
        None => "passes every constraint".to_owned(),
        Some(v) => format!("is rejected: `{}` ({})", v.constraint, v.detail),
    };
    let _ = writeln!(
        md,
        "The paper's hand choice, {}, {verdict}; {}.\n",
        optics_cell(&paper.optics),
        physics_line(paper)
    );
    if let Some(f) = &d.flights {
        let _ = writeln!(md, "## Closed loop\n");
        let _ = writeln!(
            md,
            "{} trials per row (trial-set seed {}, `{}` forests, {}×{} px), the same trials for \
             every row; defocus method, {} sensor noise. SR with Wilson 95 % interval; PLI against \
             gt-depth (flown with the recommended optics' near band: SR {:.0} %) with a bootstrap \
             95 % interval over the trials both succeed on; McNemar: exact two-sided test against \
             the paper's row on the same trials (b = trials only this row succeeds on, c = only \
             the paper's).\n",
            f.trials,
            f.trial_seed,
            f.level,
            f.resolution_px[0],
            f.resolution_px[1],
            cam.noise_preset.name(),
            f.gt_depth.success_rate_pct,
        );
        let _ = writeln!(
            md,
            "| row | optics | physics | score | SR % | 95 % | PLI % (trials) | 95 % | events/step | collisions | timeouts | vs paper b/c, p |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
        for row in &f.rows {
            let physics = if row.feasible {
                "admitted".to_owned()
            } else {
                format!("rejected ({})", row.binding.as_deref().unwrap_or("?"))
            };
            let pli = row
                .pli_pct
                .map_or("–".to_owned(), |p| format!("{p:.2} ({})", row.pli_trials));
            let pli_ci = row
                .pli_interval_pct
                .map_or("–".to_owned(), |i| format!("{:.2}–{:.2}", i.lo, i.hi));
            let mc = row.vs_paper.map_or("–".to_owned(), |m| {
                format!("{}/{}, p = {:.3}", m.only_first, m.only_second, m.p_value)
            });
            let _ = writeln!(
                md,
                "| {} | {} | {physics} | {:.3} | {:.1} | {:.1}–{:.1} | {pli} | {pli_ci} | {:.0} | {} | {} | {mc} |",
                row.label,
                optics_cell(&row.optics),
                row.physics_score,
                row.success_rate_pct,
                row.success_interval_pct.lo,
                row.success_interval_pct.hi,
                row.events_per_step,
                row.collisions,
                row.timeouts,
            );
        }
        let _ = writeln!(md);
        if let (Some(first), Some(p)) = (f.rows.first(), f.paper()) {
            let word = if first.success_interval_pct.lo > p.success_interval_pct.hi {
                "above the paper's, the intervals apart"
            } else if first.success_rate_pct > p.success_rate_pct {
                "above the paper's, the intervals overlapping"
            } else if first.success_rate_pct == p.success_rate_pct {
                "equal to the paper's"
            } else {
                "below the paper's"
            };
            let _ = writeln!(
                md,
                "The recommendation's success rate is {word} ({:.1} % vs {:.1} %).\n",
                first.success_rate_pct, p.success_rate_pct
            );
        }
        let _ = writeln!(md, "![SR against physics score](sr_vs_score.png)\n");
    }
    let _ = writeln!(md, "## Candidates\n");
    let _ = writeln!(
        md,
        "{} candidates, {} admitted. The best {} (all in `candidates.csv`):\n",
        r.candidates.len(),
        r.feasible,
        REPORT_TOP.min(r.feasible)
    );
    let _ = writeln!(
        md,
        "| rank | optics | FOV ° | band m | c(∞) px | background px | smear px | signal/cell | noise/cell | ratio | score |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for (i, c) in r.ranked().iter().take(REPORT_TOP).enumerate() {
        let p = &c.physics;
        let _ = writeln!(
            md,
            "| {} | {} | {:.1} | {:.2}–{} | {:.1} | {:.1} | {:.2} | {:.1} | {:.2} | {:.2} | {:.3} |",
            i + 1,
            optics_cell(&c.optics),
            p.field_of_view_deg,
            p.band_near_m,
            fmt_far(p.band_far_m),
            p.coc_far_px,
            p.coc_background_px,
            p.smear_px,
            p.signal_events_per_cell,
            p.noise_events_per_cell,
            p.sharpness_ratio,
            p.score
        );
    }
    let _ = writeln!(md, "\n![c(Z) of the candidates](coc.png)\n");
    let _ = writeln!(md, "## Rejected candidates\n");
    let mut by: BTreeMap<&'static str, Vec<&Candidate>> = BTreeMap::new();
    for c in r.rejected() {
        if let Some(v) = c.binding() {
            by.entry(v.constraint.name()).or_default().push(c);
        }
    }
    let _ = writeln!(
        md,
        "Each rejected candidate's binding constraint is the one it misses by the largest factor.\n"
    );
    let _ = writeln!(md, "| binding constraint | candidates | examples |");
    let _ = writeln!(md, "|---|---|---|");
    for (name, list) in &by {
        let examples: Vec<String> = list
            .iter()
            .take(REJECTED_EXAMPLES)
            .map(|c| {
                let v = c.binding().map_or(String::new(), |v| v.detail.clone());
                format!("{}: {v}", optics_cell(&c.optics))
            })
            .collect();
        let _ = writeln!(
            md,
            "| `{name}` | {} | {} |",
            list.len(),
            examples.join("; ")
        );
    }
    let _ = writeln!(
        md,
        "\nThe model behind every number is in the crate documentation of \
         `blurnav_design::physics`."
    );
    md
}

/// The c(Z) curves of the flown candidates (or the best three) and the
/// paper's optics, with the reaction distance and the blur criterion.
fn coc_plot(d: &Design) -> LinePlot {
    let r = &d.ranking;
    let mut shown: Vec<(String, Optics)> = match &d.flights {
        Some(f) => f
            .rows
            .iter()
            .map(|row| (row.label.clone(), row.optics))
            .collect(),
        None => r
            .flight_candidates(3)
            .iter()
            .enumerate()
            .map(|(i, c)| (format!("rank {}", i + 1), c.optics))
            .collect(),
    };
    if !shown.iter().any(|(l, _)| l == "paper") {
        shown.push(("paper".to_owned(), Optics::PAPER));
    }
    let (z0, z1) = COC_PLOT_Z_M;
    let steps = 200;
    let mut series: Vec<Series> = shown
        .iter()
        .map(|(label, o)| {
            let lens = o.lens(&r.camera);
            let points = (0..=steps)
                .map(|i| {
                    let z = z0 + (z1 - z0) * i as f64 / steps as f64;
                    let c = lens.coc_px(z);
                    [z, if c <= COC_PLOT_MAX_PX { c } else { f64::NAN }]
                })
                .collect();
            Series {
                label: format!(
                    "{label}: {} mm f/{} at {:.2} m",
                    o.focal_length_mm, o.f_number, o.focus_distance_m
                ),
                points,
                ..Default::default()
            }
        })
        .collect();
    let req = r.reaction.required_m;
    series.push(Series {
        label: format!("reaction distance {req:.2} m"),
        points: vec![[req, 0.0], [req, COC_PLOT_MAX_PX]],
        ..Default::default()
    });
    let crit = d.spec.criteria.blur_criterion_px;
    series.push(Series {
        label: format!("in focus: c ≤ {crit} px"),
        points: vec![[z0, crit], [z1, crit]],
        ..Default::default()
    });
    LinePlot {
        title: "circle of confusion c(Z)".to_owned(),
        x_label: "depth Z (m)".to_owned(),
        y_label: "c (px)".to_owned(),
        series,
        log_x: false,
    }
}

/// SR with its Wilson interval against the physics score, one vertical
/// bar per flown row.
fn sr_plot(f: &Flights) -> LinePlot {
    let series = f
        .rows
        .iter()
        .filter(|row| row.physics_score.is_finite())
        .map(|row| {
            let x = row.physics_score;
            let i = row.success_interval_pct;
            Series {
                label: format!("{}: {:.0} %", row.label, row.success_rate_pct),
                points: vec![[x, i.lo], [x, row.success_rate_pct], [x, i.hi]],
                ..Default::default()
            }
        })
        .collect();
    LinePlot {
        title: "closed-loop success rate (Wilson 95 %) vs physics score".to_owned(),
        x_label: "physics score (bits of near/far separation)".to_owned(),
        y_label: "success rate (%)".to_owned(),
        series,
        log_x: false,
    }
}

/// The x range of the SR plot: the scores with a margin each side, and
/// room on the right for the legend.
fn score_range(f: &Flights) -> Option<(f64, f64)> {
    let scores = f
        .rows
        .iter()
        .map(|r| r.physics_score)
        .filter(|s| s.is_finite());
    let (lo, hi) = scores.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
        (lo.min(s), hi.max(s))
    });
    if !lo.is_finite() {
        return None;
    }
    let span = (hi - lo).max(0.1);
    Some((lo - 0.15 * span, hi + 0.6 * span))
}

/// Write [`DESIGN_FILES`] into `dir` (created if missing); returns the
/// report's path.
///
/// # Errors
///
/// A file that cannot be written or a plot that cannot be drawn.
pub fn write_report(dir: impl AsRef<Path>, d: &Design) -> Result<PathBuf, DesignError> {
    let dir = dir.as_ref();
    std::fs::create_dir_all(dir).map_err(|source| DesignError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| DesignError::Io { path, source })
    };
    write("report.md", &report_markdown(d))?;
    write("candidates.csv", &candidates_csv(&d.ranking))?;
    let json = serde_json::to_string_pretty(d).map_err(|e| DesignError::Parse {
        origin: "design.json".to_owned(),
        reason: e.to_string(),
    })?;
    write("design.json", &json)?;
    let viz = |figure: &str| {
        let figure = figure.to_owned();
        move |source| DesignError::Viz { figure, source }
    };
    let coc = plot_lines_with(
        &coc_plot(d),
        &LineOptions {
            y_range: Some((0.0, COC_PLOT_MAX_PX)),
            x_range: Some(COC_PLOT_Z_M),
            hide_markers: true,
        },
        PLOT_PX.0,
        PLOT_PX.1,
    )
    .map_err(viz("coc.png"))?;
    save_png(dir.join("coc.png"), &coc).map_err(viz("coc.png"))?;
    let sr = match &d.flights {
        Some(f) if !f.rows.is_empty() => plot_lines_with(
            &sr_plot(f),
            &LineOptions {
                y_range: Some((0.0, 100.0)),
                x_range: score_range(f),
                hide_markers: false,
            },
            PLOT_PX.0,
            PLOT_PX.1,
        ),
        _ => plot_lines_with(
            &LinePlot {
                title: "no closed-loop flights (closed_loop.candidates = 0)".to_owned(),
                x_label: "physics score".to_owned(),
                y_label: "success rate (%)".to_owned(),
                series: Vec::new(),
                log_x: false,
            },
            &LineOptions {
                y_range: Some((0.0, 100.0)),
                x_range: Some((0.0, 1.0)),
                hide_markers: true,
            },
            PLOT_PX.0,
            PLOT_PX.1,
        ),
    }
    .map_err(viz("sr_vs_score.png"))?;
    save_png(dir.join("sr_vs_score.png"), &sr).map_err(viz("sr_vs_score.png"))?;
    Ok(dir.join("report.md"))
}
