//! Picture-making costs at the paper's 640×480.
//!
//! `cargo bench -p blurnav-viz` prints divan's table, then the speed-up of
//! the lookup-table colour map over evaluating the colour map per pixel
//! (the baseline), both measured in this run.

use std::hint::black_box;
use std::time::Instant;

use blurnav_core::Image;
use blurnav_viz::{
    Colormap, GifWriter, Panel, RgbImage, apply_colormap_into, compose_row, event_frame_to_rgb_into,
};

const W: usize = 640;
const H: usize = 480;

fn sharpness() -> Image<f32> {
    // A smooth field with structure, like a sharpness map.
    let data = (0..W * H)
        .map(|i| {
            let (x, y) = ((i % W) as f32, (i / W) as f32);
            ((x * 0.03).sin() * (y * 0.05).cos()).abs() * 40.0
        })
        .collect();
    Image::from_vec(W, H, data).unwrap_or_default()
}

/// Baseline: evaluate the colour map for every pixel (no table).
fn colormap_per_pixel(img: &Image<f32>, cm: Colormap, out: &mut RgbImage) {
    let (lo, hi) = blurnav_viz::value_range(img).unwrap_or((0.0, 1.0));
    out.width = img.width;
    out.height = img.height;
    out.data.clear();
    for &v in &img.data {
        out.data.extend_from_slice(&cm.rgb((v - lo) / (hi - lo)));
    }
}

#[divan::bench]
fn colormap_lut_640x480(b: divan::Bencher) {
    let img = sharpness();
    let mut out = RgbImage::default();
    b.bench_local(|| apply_colormap_into(black_box(&img), Colormap::Inferno, None, &mut out));
}

#[divan::bench]
fn colormap_per_pixel_640x480(b: divan::Bencher) {
    let img = sharpness();
    let mut out = RgbImage::default();
    b.bench_local(|| colormap_per_pixel(black_box(&img), Colormap::Inferno, &mut out));
}

#[divan::bench]
fn event_frame_640x480(b: divan::Bencher) {
    let mut counts = Image::new(W, H, 0u16);
    for (i, c) in counts.data.iter_mut().enumerate() {
        *c = u16::from((i * 2_654_435_761) % 97 == 0) * (1 + (i % 3) as u16);
    }
    let mut out = RgbImage::default();
    b.bench_local(|| event_frame_to_rgb_into(black_box(&counts), &mut out));
}

#[divan::bench]
fn gif_triptych_frame(b: divan::Bencher) {
    let row = triptych();
    b.bench_local(|| gif_frame_median_cut(black_box(&row)));
}

fn triptych() -> RgbImage {
    let img = sharpness();
    let mut a = RgbImage::default();
    apply_colormap_into(&img, Colormap::Inferno, None, &mut a);
    compose_row(&[
        Panel::new("events", a.clone()),
        Panel::new("sharpness", a.clone()),
        Panel::new("mask", a),
    ])
}

/// Baseline: the `gif` crate's NeuQuant quantiser at its recommended speed 10.
fn gif_frame_neuquant(row: &RgbImage) -> usize {
    let mut out = Vec::new();
    {
        let mut enc = match gif::Encoder::new(&mut out, row.width as u16, row.height as u16, &[]) {
            Ok(e) => e,
            Err(e) => panic!("{e}"),
        };
        let frame = gif::Frame::from_rgb_speed(row.width as u16, row.height as u16, &row.data, 10);
        enc.write_frame(&frame).unwrap_or_else(|e| panic!("{e}"));
    }
    out.len()
}

fn gif_frame_median_cut(row: &RgbImage) -> usize {
    let mut w =
        GifWriter::new(Vec::new(), row.width, row.height, 100).unwrap_or_else(|e| panic!("{e}"));
    w.add_frame(row).unwrap_or_else(|e| panic!("{e}"));
    w.finish().map(|v| v.len()).unwrap_or(0)
}

#[divan::bench]
fn gif_triptych_frame_neuquant_baseline(b: divan::Bencher) {
    let row = triptych();
    b.bench_local(|| gif_frame_neuquant(black_box(&row)));
}

fn median_ms(mut f: impl FnMut(), reps: usize) -> f64 {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

fn main() {
    divan::main();
    let img = sharpness();
    let mut out = RgbImage::default();
    let lut = median_ms(
        || apply_colormap_into(black_box(&img), Colormap::Inferno, None, &mut out),
        31,
    );
    let base = median_ms(
        || colormap_per_pixel(black_box(&img), Colormap::Inferno, &mut out),
        31,
    );
    println!(
        "colormap 640×480: LUT {lut:.3} ms, per-pixel evaluation {base:.3} ms, speed-up ×{:.1}",
        base / lut
    );
    let row = triptych();
    let mc = median_ms(
        || {
            black_box(gif_frame_median_cut(&row));
        },
        9,
    );
    let nq = median_ms(
        || {
            black_box(gif_frame_neuquant(&row));
        },
        9,
    );
    println!(
        "GIF frame {}×{}: median cut {mc:.1} ms, NeuQuant speed 10 {nq:.1} ms, speed-up ×{:.1}",
        row.width,
        row.height,
        nq / mc
    );
}
