//! The flow baseline on frames rendered from known geometry.

mod common;

use blurnav_baselines::{
    AmbiguousAs, BodyMotion, FlowConfig, FlowObstacles, GtDepthConfig, GtDepthObstacles,
};
use blurnav_core::{CameraPose, DVec3, Image, ThinLens};
use common::{Plane, motion, two_frames};

const DT_S: f64 = 0.05; // a 20 Hz loop

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Forward flight at 1 m/s towards a slanted wall, 1 m away at the left
/// image edge and 3 m at the right: an expansion field whose inverse depth
/// falls linearly across the image.
#[test]
fn expansion_gives_inverse_depth_and_ordering() {
    let lens = ThinLens::default().with_f_number(22.0);
    let pose = CameraPose::level(DVec3::new(0.0, 0.0, 1.0), 0.0);
    let wall = [Plane::wall(1.5, 0.98, 1.0)];
    let (a, b, next, depth_a) = two_frames(&lens, &pose, DVec3::X, 0.0, DT_S, &wall);
    let m = motion(&pose, &next, DT_S);
    let mut flow = FlowObstacles::new(&FlowConfig::default(), &lens).unwrap();
    let mut mask = Image::default();
    flow.compute(&a, &b, &m, DT_S, &mut mask).unwrap();

    let (cw, ch) = flow.flow_resolution();
    let s = 4;
    let inv = flow.inverse_depth_per_m();
    let mut rel_errors = Vec::new();
    let mut thirds = [(0.0, 0usize); 3];
    for j in 3..ch - 3 {
        for i in 3..cw - 3 {
            let est = f64::from(*inv.at(i, j));
            // Truth: inverse depth at the later frame of what the block saw.
            let mut truth = 0.0;
            for y in j * s..(j + 1) * s {
                for x in i * s..(i + 1) * s {
                    truth += 1.0 / (f64::from(*depth_a.at(x, y)) - DT_S);
                }
            }
            truth /= (s * s) as f64;
            let x_from_foe = ((i as f64 + 0.5) * s as f64 - 320.0).abs();
            if x_from_foe < 40.0 {
                continue; // little parallax near the FoE column
            }
            assert!(
                est.is_finite(),
                "({i},{j}) ambiguous {x_from_foe} px from the FoE"
            );
            rel_errors.push((est - truth).abs() / truth);
            let third = (3 * i / cw).min(2);
            thirds[third].0 += est;
            thirds[third].1 += 1;
        }
    }
    let median = percentile(rel_errors.clone(), 0.5);
    let p90 = percentile(rel_errors, 0.9);
    assert!(
        median < 0.1 && p90 < 0.2,
        "relative error median {median}, p90 {p90}"
    );
    let means: Vec<f64> = thirds.iter().map(|(sum, n)| sum / *n as f64).collect();
    assert!(
        means[0] > means[1] && means[1] > means[2],
        "inverse depth by third: {means:?}"
    );

    // The mask agrees with ground truth away from the FoE column.
    let (_, depth_b) = common::render(&lens, &next, &wall);
    let gt = GtDepthObstacles::new(&GtDepthConfig::default(), &lens).unwrap();
    let mut gt_mask = Image::default();
    gt.compute(&depth_b, &mut gt_mask).unwrap();
    let (mut agree, mut total) = (0, 0);
    for y in 16..464 {
        for x in (16..624).filter(|x| (*x as i32 - 320).abs() > 48) {
            total += 1;
            agree += usize::from(mask.at(x, y) == gt_mask.at(x, y));
        }
    }
    let share = agree as f64 / total as f64;
    assert!(
        share > 0.9,
        "flow mask agrees with ground truth on {share:.3} of pixels"
    );
    let near_left = (0..480).filter(|&y| *gt_mask.at(60, y) == 1).count();
    assert!(
        near_left > 400,
        "the wall's near side should be in the band"
    );
}

/// A 0.5 m wide board 1.2 m ahead and 0.45 m to the left, in front of a
/// wall at 6 m: the flow mask finds the board (away from its edges, where
/// the smoothness term blends it with the wall) and leaves the wall free,
/// flying forward (focus of expansion in the image), sideways (none) or
/// obliquely (focus of expansion on the board's side).
#[test]
fn finds_a_near_board_in_front_of_a_far_wall() {
    for velocity in [DVec3::X, DVec3::Y, DVec3::new(0.8, 0.3, 0.0)] {
        board_case(velocity);
    }
}

fn board_case(v: DVec3) {
    let lens = ThinLens::default().with_f_number(22.0);
    let pose = CameraPose::level(DVec3::new(0.0, 0.0, 1.0), 0.0);
    let scene = [
        Plane::board(1.2, 0.45, 0.25, 0.6),
        Plane::wall(6.0, 0.0, 4.0),
    ];
    let (a, b, next, _) = two_frames(&lens, &pose, v, 0.0, DT_S, &scene);
    let (_, depth_b) = common::render(&lens, &next, &scene);
    let mut flow = FlowObstacles::new(&FlowConfig::default(), &lens).expect("valid config");
    let mut mask = Image::default();
    flow.compute(&a, &b, &motion(&pose, &next, DT_S), DT_S, &mut mask)
        .expect("valid inputs");
    let gt = GtDepthObstacles::new(&GtDepthConfig::default(), &lens).expect("valid config");
    let mut gt_mask = Image::default();
    gt.compute(&depth_b, &mut gt_mask).expect("valid inputs");
    // Columns the board covers (ground truth), and a margin of 12 px.
    let board_cols: Vec<usize> = (0..640).filter(|&x| *gt_mask.at(x, 240) == 1).collect();
    let (left, right) = (board_cols[0], board_cols[board_cols.len() - 1]);
    assert!(
        right > 120 && right < 300,
        "{v}: board spans {left}..{right}"
    );
    // The focus of expansion (body +y is image left), where parallax
    // vanishes; far outside the image when flying sideways.
    let foe_x = if v.x > 0.0 {
        320.0 - lens.focal_length_px() * v.y / v.x
    } else {
        -1e9
    };
    let (mut hit, mut inside) = (0, 0);
    let (mut false_alarm, mut outside) = (0, 0);
    for y in 40..440 {
        for x in 0..640 {
            let near_edge = x + 12 > left && x < right + 12 && !(x > left + 12 && x + 12 < right);
            let near_foe = (x as f64 - foe_x).hypot(y as f64 - 240.0) < 30.0;
            if near_edge || near_foe {
                continue;
            }
            if *gt_mask.at(x, y) == 1 {
                inside += 1;
                hit += usize::from(*mask.at(x, y));
            } else {
                outside += 1;
                false_alarm += usize::from(*mask.at(x, y));
            }
        }
    }
    let recall = hit as f64 / inside as f64;
    let false_rate = false_alarm as f64 / outside as f64;
    assert!(
        recall > 0.9,
        "{v}: board found on {recall:.3} of its pixels"
    );
    assert!(
        false_rate < 0.05,
        "{v}: wall marked near on {false_rate:.3} of its pixels"
    );
}

fn obstacle_share(mask: &Image<u8>) -> f64 {
    mask.data.iter().map(|&m| f64::from(m)).sum::<f64>() / mask.len() as f64
}

/// Flying forward at 1 m/s towards a far wall (6 m) while yawing left at
/// 0.6 rad/s: the rotation moves the image by ~19 px per frame, far more
/// than the translation. De-rotated, the flow shows a far wall (free);
/// without de-rotation the rotation reads as nearness.
#[test]
fn derotation_removes_yaw_flow() {
    let lens = ThinLens::default().with_f_number(22.0);
    let pose = CameraPose::level(DVec3::new(0.0, 0.0, 1.0), 0.0);
    let wall = [Plane::wall(6.0, 0.0, 4.0)];
    let yaw_rate = 0.6;
    let (a, b, next, _) = two_frames(&lens, &pose, DVec3::X, yaw_rate, DT_S, &wall);
    let m = motion(&pose, &next, DT_S);
    assert!((m.angular_velocity_radps - DVec3::new(0.0, 0.0, yaw_rate)).length() < 1e-9);
    let config = FlowConfig {
        ambiguous_as: AmbiguousAs::Free,
        ..FlowConfig::default()
    };
    let mut flow = FlowObstacles::new(&config, &lens).unwrap();
    let mut mask = Image::default();
    flow.compute(&a, &b, &m, DT_S, &mut mask).unwrap();

    let (cw, ch) = flow.flow_resolution();
    let (ru, rv) = flow.residual_flow_px();
    let (raw_u, _) = flow.raw_flow();
    let mut raw_mean = 0.0;
    let mut residual_errors = Vec::new();
    for j in 4..ch - 4 {
        for i in 6..cw - 6 {
            let k = j * cw + i;
            raw_mean += f64::from(raw_u[k]).abs() * 4.0;
            // What the translation alone does for a wall at 6 m (depth at
            // the later frame 5.95 m), in camera pixels.
            let (x, y) = (
                (i as f64 + 0.5) * 4.0 - 320.0,
                (j as f64 + 0.5) * 4.0 - 240.0,
            );
            let z = 6.0 - DT_S;
            let (tu, tv) = (x * DT_S / z, y * DT_S / z);
            let e = (f64::from(*ru.at(i, j)) - tu).hypot(f64::from(*rv.at(i, j)) - tv);
            residual_errors.push(e);
        }
    }
    raw_mean /= residual_errors.len() as f64;
    assert!(
        raw_mean > 15.0,
        "rotation should dominate the raw flow: {raw_mean} px"
    );
    let p95 = percentile(residual_errors, 0.95);
    assert!(
        p95 < 0.5,
        "de-rotated flow is off the translation by {p95} px (p95)"
    );
    let share = obstacle_share(&mask);
    assert!(
        share < 0.02,
        "far wall marked near on {share:.3} of the image"
    );

    // Ignoring the rates leaves the rotation in and fakes nearness.
    let no_rates = BodyMotion {
        angular_velocity_radps: DVec3::ZERO,
        ..m
    };
    flow.compute(&a, &b, &no_rates, DT_S, &mut mask).unwrap();
    let share = obstacle_share(&mask);
    assert!(
        share > 0.3,
        "without de-rotation only {share:.3} marked near"
    );
}

/// Hovering (no translation): depth is unobservable everywhere, so every
/// pixel takes the configured ambiguous label; a pure rotation is still
/// removed exactly.
#[test]
fn pure_rotation_is_ambiguous_everywhere() {
    let lens = ThinLens {
        width_px: 320,
        height_px: 240,
        ..ThinLens::default().with_f_number(22.0)
    };
    let pose = CameraPose::level(DVec3::new(0.0, 0.0, 1.0), 0.0);
    let wall = [Plane::wall(3.0, 0.3, 2.0)];
    let (a, b, next, _) = two_frames(&lens, &pose, DVec3::ZERO, -0.4, DT_S, &wall);
    let m = motion(&pose, &next, DT_S);
    for (policy, want) in [(AmbiguousAs::Obstacle, 1.0), (AmbiguousAs::Free, 0.0)] {
        let config = FlowConfig {
            ambiguous_as: policy,
            ..FlowConfig::default()
        };
        let mut flow = FlowObstacles::new(&config, &lens).unwrap();
        let mut mask = Image::default();
        let n = flow.compute(&a, &b, &m, DT_S, &mut mask).unwrap();
        assert_eq!(obstacle_share(&mask), want);
        assert_eq!(n, (want as usize) * 320 * 240);
        assert!(flow.inverse_depth_per_m().data.iter().all(|v| v.is_nan()));
        let (cw, ch) = flow.flow_resolution();
        let (ru, rv) = flow.residual_flow_px();
        for j in 4..ch - 4 {
            for i in 4..cw - 4 {
                let e = ru.at(i, j).hypot(*rv.at(i, j));
                assert!(e < 0.4, "residual {e} px at ({i},{j})");
            }
        }
    }
}

#[test]
fn rejects_bad_inputs() {
    let lens = ThinLens {
        width_px: 64,
        height_px: 48,
        ..ThinLens::default()
    };
    let mut flow = FlowObstacles::new(&FlowConfig::default(), &lens).unwrap();
    let frame = Image::new(64, 48, 0.5f32);
    let mut mask = Image::default();
    let m = BodyMotion::default();
    let err = flow
        .compute(&frame, &Image::new(64, 40, 0.5), &m, DT_S, &mut mask)
        .unwrap_err();
    assert!(err.to_string().contains("current frame"), "{err}");
    let err = flow
        .compute(&frame, &frame, &m, -1.0, &mut mask)
        .unwrap_err();
    assert!(err.to_string().contains("dt_s"), "{err}");
    let nan = BodyMotion {
        velocity_mps: DVec3::new(f64::NAN, 0.0, 0.0),
        ..m
    };
    assert!(flow.compute(&frame, &frame, &nan, DT_S, &mut mask).is_err());
    let mut bad = frame.clone();
    bad.data[100] = f32::INFINITY;
    let err = flow.compute(&bad, &frame, &m, DT_S, &mut mask).unwrap_err();
    assert!(err.to_string().contains("index 100"), "{err}");
    let too_coarse = FlowConfig {
        downsample: 8,
        ..FlowConfig::default()
    };
    let err = FlowObstacles::new(&too_coarse, &lens).unwrap_err();
    assert!(err.to_string().contains("downsample"), "{err}");
    let err = toml::from_str::<FlowConfig>("[solver]\nsmothness = 1.0").unwrap_err();
    assert!(err.to_string().contains("smothness"), "{err}");
    let parsed: FlowConfig = toml::from_str("ambiguous_as = \"free\"\ndownsample = 2").unwrap();
    assert_eq!(parsed.ambiguous_as, AmbiguousAs::Free);
    assert_eq!(parsed.solver, FlowConfig::default().solver);
}
