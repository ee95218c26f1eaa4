//! Writes one of every picture this crate makes, from synthetic data, to
//! the folder given as the first argument (default `out/viz-gallery`):
//! `cargo run --release -p blurnav-viz --example gallery -- out/gallery`.

use std::path::PathBuf;

use blurnav_core::Image;
use blurnav_viz::*;

fn main() -> Result<(), VizError> {
    let dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/viz-gallery".into()),
    );
    std::fs::create_dir_all(&dir).map_err(|source| VizError::Io {
        path: dir.clone(),
        source,
    })?;
    let (w, h) = (320, 240);

    // A synthetic "forest": depth with two near trunks, luminance with bark stripes.
    let mut depth = Image::new(w, h, 8.0f32);
    let mut lum = Image::new(w, h, 0.2f32);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let (xf, yf) = (x as f32, y as f32);
            if (60..110).contains(&x) {
                depth.data[i] = 1.4;
                lum.data[i] = 0.35 + 0.25 * (yf * 0.4).sin();
            } else if (200..215).contains(&x) {
                depth.data[i] = 4.0;
                lum.data[i] = 0.3 + 0.1 * (yf * 0.3).sin();
            } else if y > 170 {
                depth.data[i] = 1.0 + 100.0 / (yf - 160.0);
                lum.data[i] = 0.15 + 0.05 * (xf * 0.2).sin();
            }
        }
    }
    // Events where the luminance gradient is high and the depth near Z_f.
    let mut counts = Image::new(w, h, 0u16);
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            let g = (lum.data[i + 1] - lum.data[i - 1]).abs()
                + (lum.data[i + w] - lum.data[i - w]).abs();
            let near = (depth.data[i] - 1.5).abs() < 0.6;
            let hash = (i as u32).wrapping_mul(2_654_435_761) >> 24;
            if (near && g > 0.02 && hash < 90) || hash < 2 {
                counts.data[i] = 1 + (hash % 3) as u16;
            }
        }
    }
    // Sharpness: box variance of counts, 16×16 (cheap stand-in).
    let mut sharp = Image::new(w, h, 0.0f32);
    for y in 0..h {
        for x in 0..w {
            let (mut s, mut s2, mut n) = (0.0, 0.0, 0.0);
            for yy in y.saturating_sub(8)..(y + 8).min(h) {
                for xx in x.saturating_sub(8)..(x + 8).min(w) {
                    let c = f32::from(counts.data[yy * w + xx]);
                    s += c;
                    s2 += c * c;
                    n += 1.0;
                }
            }
            sharp.data[y * w + x] = s2 / n - (s / n) * (s / n);
        }
    }
    let mut mask = Image::new(w, h, 0u8);
    let thr = percentile_range(&sharp, 0.0, 0.7).map_or(0.1, |r| r.1);
    for (m, &v) in mask.data.iter_mut().zip(&sharp.data) {
        *m = u8::from(v > thr);
    }

    let rendered = tone_map_luminance(&lum);
    let events = event_frame_to_rgb(&counts);
    let mut sharp_rgb = apply_colormap(&sharpness_clip(&sharp), Colormap::Inferno, None);
    overlay_mask(&mut sharp_rgb, &mask, [0, 200, 255], 0.25)?;
    outline_mask(&mut sharp_rgb, &mask, [0, 200, 255])?;
    draw_marker(&mut sharp_rgb, 160.5, 120.5, MarkerStyle::default());
    let n_ev: u32 = counts.data.iter().map(|&c| u32::from(c)).sum();
    let row = compose_row(&[
        Panel::new("rendered (f/1.6)", rendered.clone()),
        Panel::new(format!("events (1 ms, {n_ev} ev)"), events.clone()),
        Panel::new("sharpness + target", sharp_rgb.clone()),
    ]);
    save_png(dir.join("triptych.png"), &row)?;

    let depth_bar = with_colorbar(
        &depth_to_rgb_range(&depth, 1.0, 8.0),
        &Colorbar {
            colormap: Colormap::Turbo,
            range: (8.0, 1.0),
            label: "depth (m)".into(),
            inverse: true,
        },
    );
    save_png(dir.join("depth.png"), &depth_bar)?;
    let coc = Image::from_vec(
        w,
        h,
        depth
            .data
            .iter()
            .map(|&z| 9.3 * (z - 1.5).abs() / z)
            .collect(),
    )
    .unwrap_or_default();
    let coc_bar = with_colorbar(
        &coc_to_rgb(&coc, Some(10.0)),
        &Colorbar {
            colormap: Colormap::Inferno,
            range: (0.0, 10.0),
            label: "CoC (px)".into(),
            inverse: false,
        },
    );
    save_png(dir.join("coc.png"), &coc_bar)?;

    let small = |img: &RgbImage| img.resize_nearest(160, 120);
    let grid = compose_grid(
        &[
            vec![
                Panel::new("", small(&rendered)),
                Panel::new("", small(&events)),
                Panel::new("", small(&sharp_rgb)),
            ],
            vec![
                Panel::new("", small(&rendered)),
                Panel::new("", small(&events)),
                Panel::new("", small(&sharp_rgb)),
            ],
        ],
        &["f/1.6", "f/22"],
        &["rendered", "events", "sharpness"],
    );
    save_png(dir.join("grid.png"), &grid)?;

    let strips: Vec<Panel> = Colormap::ALL
        .iter()
        .map(|&cm| {
            let ramp =
                Image::from_vec(256, 1, (0..256).map(|i| i as f32).collect()).unwrap_or_default();
            Panel::new(
                cm.name(),
                apply_colormap(&ramp, cm, None).resize_nearest(256, 24),
            )
        })
        .collect();
    save_png(
        dir.join("colormaps.png"),
        &compose_grid(
            &strips.chunks(3).map(<[Panel]>::to_vec).collect::<Vec<_>>(),
            &[] as &[&str],
            &[] as &[&str],
        ),
    )?;

    let view = TopView {
        room_min_xy_m: [0.0, -5.0],
        room_max_xy_m: [24.0, 5.0],
        trunks: (0..40)
            .map(|k| {
                let u = ((k * 7919) % 997) as f64 / 997.0;
                let v = ((k * 104_729) % 991) as f64 / 991.0;
                Disc {
                    center_xy_m: [3.0 + 18.0 * u, -4.2 + 8.4 * v],
                    radius_m: 0.1 + 0.2 * ((k * 31) % 11) as f64 / 10.0,
                }
            })
            .collect(),
        start_xy_m: [1.0, 0.0],
        goal_xy_m: [23.0, 0.5],
        goal_radius_m: 0.75,
        paths: vec![
            PathLine {
                label: "gt-depth".into(),
                colour: palette(0),
                points_xy_m: (0..=44)
                    .map(|i| [1.0 + 0.5 * i as f64, 0.5 * (i as f64 * 0.2).sin()])
                    .collect(),
                collision_xy_m: None,
            },
            PathLine {
                label: "defocus (f/1.6)".into(),
                colour: palette(1),
                points_xy_m: (0..=44)
                    .map(|i| [1.0 + 0.5 * i as f64, 0.7 * (i as f64 * 0.15).sin()])
                    .collect(),
                collision_xy_m: None,
            },
            PathLine {
                label: "events-pinhole (f/22)".into(),
                colour: palette(2),
                points_xy_m: (0..=20)
                    .map(|i| [1.0 + 0.5 * i as f64, -0.05 * i as f64])
                    .collect(),
                collision_xy_m: Some([11.0, -1.0]),
            },
        ],
    };
    save_png(
        dir.join("trajectory.png"),
        &plot_top_view(&view, 1000, top_view_height_for(&view, 1000))?,
    )?;

    let ns = [1.4, 1.6, 2.8, 5.6, 11.0, 22.0];
    let sr = LinePlot {
        title: "Success rate vs aperture".into(),
        x_label: "f-number N".into(),
        y_label: "success rate (%)".into(),
        series: vec![
            Series {
                label: "defocus".into(),
                points: ns.iter().map(|&n| [n, 100.0 - 3.0 * n]).collect(),
                ..Default::default()
            },
            Series {
                label: "events-pinhole".into(),
                points: ns.iter().map(|&n| [n, 40.0 + n]).collect(),
                ..Default::default()
            },
        ],
        log_x: true,
    };
    save_png(
        dir.join("sr_vs_n.png"),
        &plot_lines_with(
            &sr,
            &LineOptions {
                y_range: Some((0.0, 100.0)),
                ..LineOptions::default()
            },
            640,
            400,
        )?,
    )?;
    let ratio = LinePlot {
        title: "Foreground / background sharpness".into(),
        x_label: "f-number N".into(),
        y_label: "sharpness ratio".into(),
        series: vec![Series {
            label: "F_near / F_far".into(),
            points: ns.iter().map(|&n| [n, 1.0 + 30.0 / n]).collect(),
            ..Default::default()
        }],
        log_x: true,
    };
    save_png(
        dir.join("sharpness_ratio.png"),
        &plot_lines(&ratio, 640, 400)?,
    )?;
    let bars = BarChart {
        title: "Success rate by trunk density".into(),
        x_label: "trunk density (per 100 m²)".into(),
        y_label: "success rate (%)".into(),
        categories: vec![
            "sparse (5)".into(),
            "medium (10)".into(),
            "dense (20)".into(),
        ],
        series: vec![
            BarSeries {
                label: "gt-depth".into(),
                values: vec![100.0, 96.0, 88.0],
                intervals: Vec::new(),
            },
            BarSeries {
                label: "defocus".into(),
                values: vec![98.0, 91.0, 74.0],
                intervals: Vec::new(),
            },
            BarSeries {
                label: "events-pinhole".into(),
                values: vec![80.0, 55.0, 31.0],
                intervals: Vec::new(),
            },
            BarSeries {
                label: "flow".into(),
                values: vec![90.0, 70.0, f64::NAN],
                intervals: Vec::new(),
            },
        ],
        y_max: Some(100.0),
    };
    save_png(dir.join("sr_by_density.png"), &plot_bars(&bars, 720, 420)?)?;

    let mut gif = GifWriter::create(dir.join("triptych.gif"), row.width, row.height, 200)?;
    gif.add_frame(&row)?;
    let mut row2 = row.clone();
    draw_text(
        &mut row2,
        "frame 2",
        20.0,
        40.0,
        &TextStyle::new(20.0, [255, 255, 255]).on_box([0, 0, 0], 0.6, 4.0),
    );
    gif.add_frame(&row2)?;
    gif.finish()?;
    println!("wrote {}", dir.display());
    Ok(())
}

/// Clip the sharpness at its 99.5th percentile for display.
fn sharpness_clip(s: &Image<f32>) -> Image<f32> {
    let hi = percentile_range(s, 0.0, 0.995).map_or(1.0, |r| r.1);
    Image::from_vec(
        s.width,
        s.height,
        s.data.iter().map(|v| v.min(hi)).collect(),
    )
    .unwrap_or_default()
}
