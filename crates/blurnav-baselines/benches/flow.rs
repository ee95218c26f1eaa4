//! The flow baseline's perception step at the paper's 640×480.
//!
//! `cargo bench -p blurnav-baselines --bench flow` prints divan's table and
//! then a summary: ms per step of the default (flow at 1/4 resolution)
//! against the same solver at full resolution, measured in the same run,
//! and the share of a 20 Hz loop's 50 ms budget.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use blurnav_baselines::{BodyMotion, FlowConfig, FlowObstacles, GtDepthConfig, GtDepthObstacles};
use blurnav_core::{CameraPose, DVec3, Image, ThinLens};

const DT_S: f64 = 0.05;

struct Setup {
    lens: ThinLens,
    a: Image<f32>,
    b: Image<f32>,
    depth: Image<f32>,
    motion: BodyMotion,
}

fn setup() -> Setup {
    let lens = ThinLens::default().with_f_number(22.0);
    let pose = CameraPose::level(DVec3::new(0.0, 0.0, 1.0), 0.0);
    let scene = [common::Plane::wall(1.5, 0.98, 1.0)];
    let (a, b, next, depth) = common::two_frames(&lens, &pose, DVec3::X, 0.3, DT_S, &scene);
    let motion = common::motion(&pose, &next, DT_S);
    Setup {
        lens,
        a,
        b,
        depth,
        motion,
    }
}

fn flow_step(s: &Setup, downsample: u32) -> impl FnMut() -> usize {
    let config = FlowConfig {
        downsample,
        ..FlowConfig::default()
    };
    let mut flow = FlowObstacles::new(&config, &s.lens).expect("valid config");
    let mut mask = Image::default();
    move || {
        flow.compute(black_box(&s.a), black_box(&s.b), &s.motion, DT_S, &mut mask)
            .expect("valid frames")
    }
}

#[divan::bench(args = [4, 2])]
fn flow_640x480(bencher: divan::Bencher, downsample: u32) {
    let s = setup();
    let mut step = flow_step(&s, downsample);
    bencher.bench_local(&mut step);
}

#[divan::bench]
fn gt_depth_640x480(bencher: divan::Bencher) {
    let s = setup();
    let gt = GtDepthObstacles::new(&GtDepthConfig::default(), &s.lens).expect("valid config");
    let mut mask = Image::default();
    bencher.bench_local(|| {
        gt.compute(black_box(&s.depth), &mut mask)
            .expect("valid depth")
    });
}

fn median_ms(mut step: impl FnMut() -> usize, runs: usize) -> f64 {
    step(); // warm up (first call sizes the buffers)
    let mut times: Vec<f64> = (0..runs)
        .map(|_| {
            let t = Instant::now();
            black_box(step());
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[runs / 2]
}

fn main() {
    divan::main();
    let s = setup();
    let quarter = median_ms(flow_step(&s, 4), 21);
    let full = median_ms(flow_step(&s, 1), 5);
    println!(
        "flow step 640x480, flow at 160x120 (default): {quarter:.2} ms/step median \
         ({:.0} Hz, {:.0}% of a 20 Hz budget); same solver at full 640x480: {full:.1} ms/step; \
         ratio full/quarter = {:.1}x",
        1e3 / quarter,
        quarter / 50.0 * 100.0,
        full / quarter
    );
}
