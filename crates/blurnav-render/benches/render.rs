//! Rendering throughput at the paper's 640×480, f/1.6, on a 2-thread pool.
//!
//! Prints frames/s for fast mode (the closed loop's), the pinhole render as
//! the baseline it is measured against (fast = pinhole + DoF gather), and
//! exact-mode seconds per frame at the tests' 64 samples per pixel. Then
//! divan times each mode.
//!
//! `cargo bench -p blurnav-render --bench render`

use std::time::Instant;

use blurnav_core::{CameraPose, DVec3, ThinLens};
use blurnav_render::{DofMode, Frame, RenderConfig, Renderer};
use blurnav_scene::{ForestParams, Scene};

fn setup(mode: DofMode) -> (Renderer, Scene, CameraPose, Frame) {
    let lens = ThinLens::default();
    let config = RenderConfig { dof: mode, ..RenderConfig::default() };
    let renderer = Renderer::new(&lens, &config).expect("valid lens");
    let scene = Scene::generate(&ForestParams::default(), 1).expect("default scene");
    let pose = CameraPose::level(DVec3::new(1.5, 5.0, 1.2), 0.0);
    (renderer, scene, pose, Frame::new(640, 480))
}

fn pool() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("thread pool")
}

fn seconds_per_frame(mode: DofMode, pose_of: impl Fn(usize) -> CameraPose + Sync, frames: usize) -> f64 {
    let (mut r, scene, _, mut frame) = setup(mode);
    pool().install(|| {
        r.render(&scene, &pose_of(0), &mut frame).expect("render");
        let t0 = Instant::now();
        for k in 0..frames {
            r.render(&scene, &pose_of(k), &mut frame).expect("render");
        }
        t0.elapsed().as_secs_f64() / frames as f64
    })
}

fn main() {
    if let Ok(m) = std::env::var("BLURNAV_PROFILE_TMP") {
        let mode = if m == "fast" { DofMode::Fast } else { DofMode::Pinhole };
        let (mut r, scene, pose, mut frame) = setup(mode);
        let t0 = Instant::now();
        for _ in 0..40 { r.render(&scene, &pose, &mut frame).expect("render"); }
        println!("{m}: {:.2} ms/frame", t0.elapsed().as_secs_f64() * 1e3 / 40.0);
        return;
    }
    let moving = |k: usize| CameraPose::level(DVec3::new(1.5 + 0.01 * k as f64, 5.0, 1.2), 0.0);
    let tilted = |k: usize| CameraPose {
        pitch_rad: 0.05,
        roll_rad: 0.03,
        ..CameraPose::level(DVec3::new(1.5 + 0.01 * k as f64, 5.0, 1.2), 0.0)
    };
    let pin = seconds_per_frame(DofMode::Pinhole, moving, 60);
    let fast = seconds_per_frame(DofMode::Fast, moving, 60);
    let fast_tilted = seconds_per_frame(DofMode::Fast, tilted, 30);
    let exact = seconds_per_frame(DofMode::Exact, moving, 1);
    println!("render 640x480 f/1.6, 2 threads:");
    println!("  pinhole (baseline)   {:8.1} frames/s", 1.0 / pin);
    println!("  fast, level camera   {:8.1} frames/s  ({:.2}x the pinhole time)", 1.0 / fast, fast / pin);
    println!("  fast, tilted camera  {:8.1} frames/s  ({:.2}x)", 1.0 / fast_tilted, fast_tilted / pin);
    println!("  exact, 64 spp        {:8.2} s/frame   ({:.0}x the fast time)", exact, exact / fast);
    divan::main();
}

#[divan::bench(args = [DofMode::Pinhole, DofMode::Fast])]
fn frame(bencher: divan::Bencher, mode: DofMode) {
    let (mut r, scene, pose, mut frame) = setup(mode);
    let pool = pool();
    bencher.bench_local(|| pool.install(|| r.render(&scene, &pose, &mut frame).expect("render")));
}
