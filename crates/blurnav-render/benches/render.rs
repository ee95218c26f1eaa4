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
    let config = RenderConfig {
        dof: mode,
        ..RenderConfig::default()
    };
    let renderer = Renderer::new(&lens, &config).expect("valid lens");
    let scene = Scene::generate(&ForestParams::default(), 1).expect("default scene");
    let pose = CameraPose::level(DVec3::new(1.5, 5.0, 1.2), 0.0);
    (renderer, scene, pose, Frame::new(640, 480))
}

fn pool() -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("thread pool")
}

/// CPU seconds (user + system) this process has used, from
/// `/proc/self/stat` (Linux; `None` elsewhere). On a shared machine wall
/// time measures the neighbours too; CPU time measures the work.
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0) // USER_HZ is 100 on Linux
}

/// (wall seconds per frame, CPU seconds per frame) on the 2-thread pool.
fn seconds_per_frame(
    mode: DofMode,
    pose_of: impl Fn(usize) -> CameraPose + Sync,
    frames: usize,
) -> (f64, Option<f64>) {
    let (mut r, scene, _, mut frame) = setup(mode);
    pool().install(|| {
        r.render(&scene, &pose_of(0), &mut frame).expect("render");
        let c0 = process_cpu_s();
        let t0 = Instant::now();
        for k in 0..frames {
            r.render(&scene, &pose_of(k), &mut frame).expect("render");
        }
        let wall = t0.elapsed().as_secs_f64() / frames as f64;
        let cpu = c0
            .zip(process_cpu_s())
            .map(|(a, b)| (b - a) / frames as f64);
        (wall, cpu)
    })
}

fn report(name: &str, (wall, cpu): (f64, Option<f64>), baseline: f64) {
    let cpu_txt = cpu.map_or("n/a".to_string(), |c| {
        format!(
            "{:.1} ms CPU/frame -> {:.0} frames/s on 2 idle cores",
            1e3 * c,
            2.0 / c
        )
    });
    println!(
        "  {name:<22} {:7.1} frames/s wall ({:.2}x the pinhole time); {cpu_txt}",
        1.0 / wall,
        wall / baseline
    );
}

fn main() {
    let moving = |k: usize| CameraPose::level(DVec3::new(1.5 + 0.01 * k as f64, 5.0, 1.2), 0.0);
    let tilted = |k: usize| CameraPose {
        pitch_rad: 0.05,
        roll_rad: 0.03,
        ..CameraPose::level(DVec3::new(1.5 + 0.01 * k as f64, 5.0, 1.2), 0.0)
    };
    if let Ok(n) = std::env::var("BLURNAV_PROFILE_FAST") {
        // Profiling aid: only the level fast-mode loop, `n` frames.
        let n = n.parse().unwrap_or(100);
        let fast = seconds_per_frame(DofMode::Fast, moving, n);
        report("fast, level camera", fast, fast.0);
        return;
    }
    let pin = seconds_per_frame(DofMode::Pinhole, moving, 60);
    let fast = seconds_per_frame(DofMode::Fast, moving, 60);
    let fast_tilted = seconds_per_frame(DofMode::Fast, tilted, 30);
    let exact = seconds_per_frame(DofMode::Exact, moving, 1);
    println!("render 640x480 f/1.6, default scene, 2 threads (target: fast >= 150 frames/s):");
    report("pinhole (baseline)", pin, pin.0);
    report("fast, level camera", fast, pin.0);
    report("fast, tilted camera", fast_tilted, pin.0);
    println!(
        "  exact, 64 spp          {:7.2} s/frame wall ({:.0}x the fast time); {}",
        exact.0,
        exact.0 / fast.0,
        exact
            .1
            .map_or("n/a".into(), |c| format!("{c:.2} CPU-s/frame"))
    );
    divan::main();
}

#[divan::bench(args = [DofMode::Pinhole, DofMode::Fast])]
fn frame(bencher: divan::Bencher, mode: DofMode) {
    let (mut r, scene, pose, mut frame) = setup(mode);
    let pool = pool();
    bencher.bench_local(|| pool.install(|| r.render(&scene, &pose, &mut frame).expect("render")));
}
