//! The shared free-space policy, on hand-made masks and through the whole
//! defocus pipeline.
#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

mod common;

use blurnav_core::{Image, RobotConfig, ThinLens};
use blurnav_focus::{
    Command, Perception, PerceptionConfig, PolicyConfig, PolicyState, command_from_obstacle_mask,
};
use common::{Band, step_window, synthetic_window};

/// A mask `w × h` with the sensor columns `[u0, u1)` blocked in every row.
fn band_mask(w: usize, h: usize, bands: &[(f64, f64)]) -> Image<u8> {
    let mut m = Image::new(w, h, 0u8);
    for y in 0..h {
        for x in 0..w {
            let u = (x as f64 + 0.5) * 640.0 / w as f64;
            if bands.iter().any(|&(u0, u1)| (u0..u1).contains(&u)) {
                *m.at_mut(x, y) = 1;
            }
        }
    }
    m
}

fn policy(mask: &Image<u8>, goal_yaw: f64, config: &PerceptionConfig) -> Command {
    let lens = ThinLens::default().sensor_geometry();
    command_from_obstacle_mask(mask, goal_yaw, 0.0, &lens, config, &mut PolicyState::new())
}

fn assert_finite(c: &Command) {
    assert!(
        c.target_yaw_rad.is_finite() && c.target_pitch_rad.is_finite(),
        "{c:?}"
    );
    assert!(c.velocity_body_mps.iter().all(|v| v.is_finite()), "{c:?}");
}

/// Half the angle the robot plus margin subtends at Z_f (defaults).
fn half_width_rad() -> f64 {
    (0.3f64 / 1.5).atan()
}

/// The clearance margin the geometry of the tests below is drawn for:
/// 0.3 m of clearance with the default 0.25 m radius (the default margin
/// is wider, which only moves where a trunk starts to block).
const MARGIN_03_M: f64 = 0.05;

#[test]
fn all_clear_gives_the_goal_bearing() {
    let config = PerceptionConfig::default();
    let clear = Image::new(80, 60, 0u8);
    for goal in [0.0, 0.2, -0.4, 1.0, -2.5] {
        let c = policy(&clear, goal, &config);
        assert!(!c.blocked);
        assert_eq!(c.target_yaw_rad, goal);
        let lateral = (1.5 * goal.clamp(-1.4, 1.4).tan()).clamp(-1.0, 1.0);
        assert_eq!(c.velocity_body_mps, [1.5, lateral, 0.0]);
        assert_eq!(c.target_px.is_some(), goal.abs() < 0.47, "{goal}: {c:?}");
    }
    let c = policy(&clear, 0.0, &config);
    assert_eq!(c.target_px, Some([320.0, 240.0]));
}

#[test]
fn all_blocked_gives_a_defined_brake() {
    let full = Image::new(80, 60, 1u8);
    let c = policy(&full, 0.1, &PerceptionConfig::default());
    assert!(c.blocked);
    assert_finite(&c);
    assert_eq!(c.velocity_body_mps, [0.0, 0.0, 0.0]);
    assert_eq!(c.target_px, None);
    // With an escape speed it strafes towards the goal's side (occupancy is symmetric).
    let config = PerceptionConfig {
        policy: PolicyConfig {
            blocked_lateral_speed_mps: 0.5,
            ..Default::default()
        },
        ..Default::default()
    };
    assert_eq!(
        policy(&full, 0.1, &config).velocity_body_mps,
        [0.0, 0.5, 0.0]
    );
    assert_eq!(
        policy(&full, -0.1, &config).velocity_body_mps,
        [0.0, -0.5, 0.0]
    );
    // NaN goal and an empty mask: still defined.
    let c = policy(&full, f64::NAN, &config);
    assert_finite(&c);
    let c = policy(&Image::new(0, 0, 0u8), 0.0, &config);
    assert!(c.blocked);
    assert_finite(&c);
    // An unvalidated, nonsensical configuration and lens: still finite.
    let nonsense = PerceptionConfig {
        policy: PolicyConfig {
            goal_weight: f64::NAN,
            max_lateral_speed_mps: -1.0,
            forward_speed_mps: f64::INFINITY,
            ..Default::default()
        },
        robot: RobotConfig { radius_m: f64::NAN },
        ..Default::default()
    };
    let zero_lens = ThinLens {
        focal_length_m: 0.0,
        focus_distance_m: 0.0,
        ..ThinLens::default()
    };
    for mask in [
        band_mask(80, 60, &[(200.0, 300.0)]),
        Image::new(80, 60, 0u8),
        full.clone(),
    ] {
        for lens in [ThinLens::default(), zero_lens.clone()].map(|l| l.sensor_geometry()) {
            let c = command_from_obstacle_mask(
                &mask,
                0.3,
                0.0,
                &lens,
                &nonsense,
                &mut PolicyState::new(),
            );
            assert_finite(&c);
        }
    }
    // Two trunks leaving only a gap narrower than the robot: blocked too.
    let c = policy(
        &band_mask(80, 60, &[(0.0, 250.0), (390.0, 640.0)]),
        0.0,
        &PerceptionConfig {
            policy: PolicyConfig {
                fill_gap_m: 0.0,
                ..Default::default()
            },
            ..Default::default()
        },
    );
    assert!(
        c.blocked,
        "a 140 px gap is narrower than the robot's 249 px: {c:?}"
    );
}

#[test]
fn sharp_band_gives_target_on_the_clear_side() {
    let lens = ThinLens::default().sensor_geometry();
    let mut config = PerceptionConfig::default();
    config.policy.clearance_margin_m = MARGIN_03_M;
    // A near trunk left of centre, goal ahead: go right of it, with clearance.
    let events = synthetic_window(
        1,
        640,
        480,
        &[Band {
            x0: 200,
            x1: 300,
            density: 0.2,
        }],
        0.001,
        0,
        1000,
    );
    let mut p = Perception::new(&lens, &config).unwrap();
    let c = step_window(&mut p, events.as_slice(), 0, 1000);
    assert!(!c.blocked);
    assert_eq!(c.events_in_window, events.len());
    let band_right_edge = lens.column_to_yaw_rad(300.0);
    assert!(
        c.target_yaw_rad < band_right_edge - half_width_rad(),
        "{c:?}"
    );
    assert!(c.velocity_body_mps[1] < 0.0, "right is negative y: {c:?}");
    let [u, _] = c.target_px.unwrap();
    assert!(u > 300.0 + 100.0, "{c:?}");
    // The mask marks the band and little else.
    let mask = p.obstacle_mask();
    let at = |u: usize| {
        mask.data
            .iter()
            .skip(u / 8)
            .step_by(80)
            .filter(|&&m| m != 0)
            .count()
    };
    assert!(
        at(250) > 50 && at(500) == 0 && at(100) == 0,
        "{} {} {}",
        at(250),
        at(500),
        at(100)
    );

    // A trunk dead ahead: the side follows the goal bearing.
    let events = synthetic_window(
        2,
        640,
        480,
        &[Band {
            x0: 270,
            x1: 370,
            density: 0.2,
        }],
        0.001,
        0,
        1000,
    );
    for goal in [0.3, -0.3] {
        let mut p = Perception::new(&lens, &config).unwrap();
        p.set_goal_bearing(goal, 0.0);
        let c = step_window(&mut p, events.as_slice(), 0, 1000);
        assert!(!c.blocked);
        assert!(c.target_yaw_rad * goal > 0.0, "goal {goal}: {c:?}");
        assert!(
            c.target_yaw_rad.abs() > lens.column_to_yaw_rad(270.0),
            "{c:?}"
        );
    }
    // The trunk far off to the side does not disturb a clear goal bearing.
    let events = synthetic_window(
        3,
        640,
        480,
        &[Band {
            x0: 0,
            x1: 90,
            density: 0.2,
        }],
        0.001,
        0,
        1000,
    );
    let mut p = Perception::new(&lens, &config).unwrap();
    let c = step_window(&mut p, events.as_slice(), 0, 1000);
    assert_eq!(c.target_yaw_rad, 0.0, "{c:?}");
}

#[test]
fn noise_alone_is_not_an_obstacle() {
    let lens = ThinLens::default().sensor_geometry();
    let mut p = Perception::new(&lens, &PerceptionConfig::default()).unwrap();
    p.set_goal_bearing(0.1, 0.0);
    for seed in 0..3 {
        // 0.2 % of the pixels per ms: ~2 Hz per pixel of noise.
        let events = synthetic_window(10 + seed, 640, 480, &[], 0.002, 0, 1000);
        let c = step_window(&mut p, events.as_slice(), 0, 1000);
        assert!(!c.blocked);
        assert_eq!(c.target_yaw_rad, 0.1, "{c:?}");
        assert_eq!(
            p.obstacle_mask().data.iter().filter(|&&m| m != 0).count(),
            0
        );
    }
}

#[test]
fn hole_inside_a_trunk_outline_is_filled() {
    // A 0.4 m trunk 0.8 m dead ahead spans 311 px; flying at it, only its
    // outline fires (focus of expansion). Without filling, the hole looks
    // like a free region wide enough for the robot and the goal bearing
    // (straight ahead) lies in it: the policy would fly into the trunk.
    let half = 0.2 * 622.222 / 0.8;
    let (u0, u1) = (320.0 - half, 320.0 + half);
    let mask = band_mask(80, 60, &[(u0, u0 + 16.0), (u1 - 16.0, u1)]);
    let unfilled = policy(
        &mask,
        0.0,
        &PerceptionConfig {
            policy: PolicyConfig {
                fill_gap_m: 0.0,
                ..Default::default()
            },
            ..Default::default()
        },
    );
    assert_eq!(unfilled.target_yaw_rad, 0.0, "the trap: {unfilled:?}");
    let c = policy(&mask, 0.0, &PerceptionConfig::default());
    assert!(!c.blocked);
    let lens = ThinLens::default().sensor_geometry();
    assert!(c.target_yaw_rad.abs() > lens.column_to_yaw_rad(u0), "{c:?}");
}

#[test]
fn speckle_and_floor_rows_are_ignored() {
    let config = PerceptionConfig::default();
    // One 8 px column: narrower than min_obstacle_width_m at Z_f (20.7 px).
    let c = policy(&band_mask(80, 60, &[(320.0, 328.0)]), 0.0, &config);
    assert_eq!(c.target_yaw_rad, 0.0, "{c:?}");
    // Obstacle only in the bottom 15 % of the rows (the floor): below
    // column_occupancy_min.
    let mut m = Image::new(80, 60, 0u8);
    for y in 51..60 {
        m.row_mut(y).fill(1);
    }
    let c = policy(&m, 0.0, &config);
    assert_eq!(c.target_yaw_rad, 0.0, "{c:?}");
    assert!(!c.blocked);
}

#[test]
fn policy_is_resolution_agnostic() {
    let config = PerceptionConfig::default();
    let coarse = band_mask(80, 60, &[(160.0, 320.0)]);
    let full = band_mask(640, 480, &[(160.0, 320.0)]);
    let a = policy(&coarse, 0.05, &config);
    let b = policy(&full, 0.05, &config);
    assert!(
        (a.target_yaw_rad - b.target_yaw_rad).abs() < 1e-12,
        "{a:?} vs {b:?}"
    );
    assert!(
        a.target_yaw_rad
            < ThinLens::default()
                .sensor_geometry()
                .column_to_yaw_rad(320.0)
    );
}

#[test]
fn hysteresis_keeps_the_chosen_side() {
    let lens = ThinLens::default().sensor_geometry();
    let config = PerceptionConfig::default();
    let mut state = PolicyState::new();
    // Dead ahead, symmetric: the tie goes left.
    let centred = band_mask(80, 60, &[(240.0, 400.0)]);
    let first = command_from_obstacle_mask(&centred, 0.0, 0.0, &lens, &config, &mut state);
    assert!(first.target_yaw_rad > 0.0, "{first:?}");
    // The trunk drifts 8 px left: the right side is now slightly nearer the
    // goal, by less than the switch penalty: stay left.
    let drifted = band_mask(80, 60, &[(232.0, 392.0)]);
    let second = command_from_obstacle_mask(&drifted, 0.0, 0.0, &lens, &config, &mut state);
    assert!(second.target_yaw_rad > 0.0, "{second:?}");
    // Without hysteresis (no switch penalty, no dodge commitment) it flips.
    let no_penalty = PerceptionConfig {
        policy: PolicyConfig {
            switch_penalty_rad: 0.0,
            commit_margin_rad: 0.0,
            ..config.policy.clone()
        },
        ..config.clone()
    };
    let mut state = PolicyState::new();
    command_from_obstacle_mask(&centred, 0.0, 0.0, &lens, &no_penalty, &mut state);
    let flipped = command_from_obstacle_mask(&drifted, 0.0, 0.0, &lens, &no_penalty, &mut state);
    assert!(flipped.target_yaw_rad < 0.0, "{flipped:?}");
    assert_eq!(state.regions().len(), 2);
    assert!(state.blocked_columns()[39] && !state.blocked_columns()[0]);
}

#[test]
fn occupancy_smoothing_outlasts_a_one_window_flicker() {
    // A trunk band seen for many windows, then one empty window (a 1 ms
    // window in which its pixels happened not to fire): with smoothing the
    // policy still steers around it; without, it turns back to the goal.
    let lens = ThinLens::default().sensor_geometry();
    let trunk = band_mask(160, 120, &[(280.0, 360.0)]);
    let empty = band_mask(160, 120, &[]);
    let run = |smoothing: f64| {
        let config = PerceptionConfig {
            policy: PolicyConfig {
                occupancy_smoothing: smoothing,
                occupancy_hold: 0.0,
                // The live view alone: a robot that never moves would
                // carry its remembered obstacles forever.
                memory_windows: 0,
                ..Default::default()
            },
            ..PerceptionConfig::default()
        };
        let mut state = PolicyState::new();
        for _ in 0..10 {
            let c = command_from_obstacle_mask(&trunk, 0.0, 0.0, &lens, &config, &mut state);
            assert!(c.target_yaw_rad.abs() > 0.05, "dodges the trunk: {c:?}");
        }
        command_from_obstacle_mask(&empty, 0.0, 0.0, &lens, &config, &mut state)
    };
    let smoothed = run(0.75);
    assert_finite(&smoothed);
    assert!(smoothed.target_yaw_rad.abs() > 0.05, "{smoothed:?}");
    let memoryless = run(0.0);
    assert_eq!(memoryless.target_yaw_rad, 0.0, "{memoryless:?}");
    // Reset forgets the memory.
    let config = PerceptionConfig::default();
    let mut state = PolicyState::new();
    command_from_obstacle_mask(&trunk, 0.0, 0.0, &lens, &config, &mut state);
    state.reset();
    let c = command_from_obstacle_mask(&empty, 0.0, 0.0, &lens, &config, &mut state);
    assert_eq!(c.target_yaw_rad, 0.0);
}

#[test]
fn occupancy_hold_blocks_at_once_and_outlasts_flicker() {
    // Peak hold: a trunk that appears is dodged in its first window (a
    // moving average would lag it), and one empty window later it is still
    // remembered; after a few empty windows the memory has decayed.
    let lens = ThinLens::default().sensor_geometry();
    let trunk = band_mask(160, 120, &[(280.0, 360.0)]);
    let empty = band_mask(160, 120, &[]);
    let config = PerceptionConfig {
        policy: PolicyConfig {
            occupancy_hold: 0.6,
            commit_margin_rad: 0.0,
            commit_release_windows: 1,
            // The live view alone: a robot that never moves would
            // carry its remembered obstacles forever.
            memory_windows: 0,
            ..Default::default()
        },
        ..PerceptionConfig::default()
    };
    let mut state = PolicyState::new();
    let first = command_from_obstacle_mask(&trunk, 0.0, 0.0, &lens, &config, &mut state);
    assert!(
        first.target_yaw_rad.abs() > 0.05,
        "dodged at once: {first:?}"
    );
    // 1.0 → 0.6 → 0.36: still ≥ 0.25 (column_occupancy_min) for two windows.
    for k in 0..2 {
        let c = command_from_obstacle_mask(&empty, 0.0, 0.0, &lens, &config, &mut state);
        assert!(c.target_yaw_rad.abs() > 0.05, "empty window {k}: {c:?}");
    }
    // 0.216 < 0.25: forgotten.
    let c = command_from_obstacle_mask(&empty, 0.0, 0.0, &lens, &config, &mut state);
    assert_eq!(c.target_yaw_rad, 0.0, "{c:?}");
    // The moving average alone at 0.8 does not block the first window.
    let lagging = PerceptionConfig {
        policy: PolicyConfig {
            occupancy_smoothing: 0.8,
            occupancy_hold: 0.0,
            ..config.policy.clone()
        },
        ..config.clone()
    };
    let mut state = PolicyState::new();
    command_from_obstacle_mask(&empty, 0.0, 0.0, &lens, &lagging, &mut state);
    let c = command_from_obstacle_mask(&trunk, 0.0, 0.0, &lens, &lagging, &mut state);
    assert_eq!(c.target_yaw_rad, 0.0, "lags the onset: {c:?}");
}

#[test]
fn a_dodge_keeps_its_side_until_the_goal_bearing_stays_clear() {
    let lens = ThinLens::default().sensor_geometry();
    let config = PerceptionConfig {
        policy: PolicyConfig {
            occupancy_hold: 0.0,
            commit_margin_rad: 0.35,
            commit_release_windows: 3,
            // The live view alone: a robot that never moves would
            // carry its remembered obstacles forever.
            memory_windows: 0,
            ..Default::default()
        },
        ..PerceptionConfig::default()
    };
    let mut state = PolicyState::new();
    let centred = band_mask(80, 60, &[(240.0, 400.0)]);
    let first = command_from_obstacle_mask(&centred, 0.0, 0.0, &lens, &config, &mut state);
    assert!(first.target_yaw_rad > 0.0, "tie goes left: {first:?}");
    assert_eq!(state.committed_side(), 1);
    // The trunk drifts 48 px left: the right side is nearer the goal by
    // more than the switch penalty (0.1 rad) but less than the commitment.
    let drifted = band_mask(80, 60, &[(192.0, 352.0)]);
    let c = command_from_obstacle_mask(&drifted, 0.0, 0.0, &lens, &config, &mut state);
    assert!(c.target_yaw_rad > 0.0, "stays left: {c:?}");
    let uncommitted = PerceptionConfig {
        policy: PolicyConfig {
            commit_margin_rad: 0.0,
            ..config.policy.clone()
        },
        ..config.clone()
    };
    let mut fresh = PolicyState::new();
    command_from_obstacle_mask(&centred, 0.0, 0.0, &lens, &uncommitted, &mut fresh);
    let c = command_from_obstacle_mask(&drifted, 0.0, 0.0, &lens, &uncommitted, &mut fresh);
    assert!(c.target_yaw_rad < 0.0, "flips without commitment: {c:?}");
    assert_eq!(fresh.committed_side(), 0, "0 disables the commitment");

    // Past the trunk the goal bearing is clear, but the goal lies right,
    // on the trunk's side: the target may not cross the axis towards it
    // until the commitment is released (3 clear windows).
    let clear = band_mask(80, 60, &[]);
    for k in 0..2 {
        let c = command_from_obstacle_mask(&clear, -0.2, 0.0, &lens, &config, &mut state);
        assert_eq!(c.target_yaw_rad, 0.0, "clear window {k}: {c:?}");
        assert_eq!(c.velocity_body_mps[1], 0.0);
        assert_eq!(state.committed_side(), 1);
    }
    let c = command_from_obstacle_mask(&clear, -0.2, 0.0, &lens, &config, &mut state);
    assert_eq!(c.target_yaw_rad, -0.2, "released: {c:?}");
    assert_eq!(state.committed_side(), 0);
    // A goal on the dodge side is never held back.
    let mut state = PolicyState::new();
    command_from_obstacle_mask(&centred, 0.0, 0.0, &lens, &config, &mut state);
    let c = command_from_obstacle_mask(&clear, 0.2, 0.0, &lens, &config, &mut state);
    assert_eq!(c.target_yaw_rad, 0.2, "{c:?}");
    // Reset forgets the commitment.
    state.reset();
    assert_eq!(state.committed_side(), 0);
}

#[test]
fn clearance_nearer_than_focus_widens_the_inflation() {
    // A trunk just right of the goal bearing: at Z_f the clearance angle
    // leaves the goal bearing clear; computed at 1 m it does not.
    let lens = ThinLens::default().sensor_geometry();
    let edge_u = 320.0 + 1.2 * lens.focal_length_px * (0.3f64 / 1.5).atan().tan();
    let mask = band_mask(160, 120, &[(edge_u, edge_u + 80.0)]);
    let at_focus = PerceptionConfig {
        policy: PolicyConfig {
            clearance_distance_m: None,
            clearance_margin_m: MARGIN_03_M,
            // The live view alone: a robot that never moves would
            // carry its remembered obstacles forever.
            memory_windows: 0,
            ..Default::default()
        },
        ..PerceptionConfig::default()
    };
    let c = policy(&mask, 0.0, &at_focus);
    assert_eq!(c.target_yaw_rad, 0.0, "{c:?}");
    let near = PerceptionConfig {
        policy: PolicyConfig {
            clearance_distance_m: Some(1.0),
            clearance_margin_m: MARGIN_03_M,
            // The live view alone: a robot that never moves would
            // carry its remembered obstacles forever.
            memory_windows: 0,
            ..Default::default()
        },
        ..PerceptionConfig::default()
    };
    let c = policy(&mask, 0.0, &near);
    assert!(c.target_yaw_rad > 0.0, "dodges left: {c:?}");
    let half = (0.3f64 / 1.0).atan();
    // At least the clear bearing nearest the goal (to a mask column, 4 px).
    let clear_right = lens.column_to_yaw_rad(edge_u) + half;
    assert!(
        c.target_yaw_rad >= clear_right - 0.01,
        "{c:?} vs {clear_right}"
    );
}

#[test]
fn dodging_slows_forward_but_keeps_the_lateral_command() {
    let lens = ThinLens::default().sensor_geometry();
    let config = PerceptionConfig {
        policy: PolicyConfig {
            dodge_forward_speed_mps: Some(0.75),
            ..Default::default()
        },
        ..PerceptionConfig::default()
    };
    let trunk = band_mask(160, 120, &[(280.0, 360.0)]);
    let c = command_from_obstacle_mask(&trunk, 0.0, 0.0, &lens, &config, &mut PolicyState::new());
    assert_eq!(c.velocity_body_mps[0], 0.75);
    let lateral = (1.5 * c.target_yaw_rad.tan()).clamp(-1.0, 1.0);
    assert!((c.velocity_body_mps[1] - lateral).abs() < 1e-12, "{c:?}");
    let clear = band_mask(160, 120, &[]);
    let c = command_from_obstacle_mask(&clear, 0.1, 0.0, &lens, &config, &mut PolicyState::new());
    assert_eq!(c.velocity_body_mps[0], 1.5);
}

#[test]
fn the_memory_stands_in_only_for_an_obstacle_the_view_has_lost() {
    // The trunk of `clearance_nearer_than_focus_widens_the_inflation`: the
    // live clearance at Z_f leaves the goal bearing clear, the memory's
    // (taken at the band's near depth) would not.
    let lens = ThinLens::default().sensor_geometry();
    let edge_u = 320.0 + 1.2 * lens.focal_length_px * (0.3f64 / 1.5).atan().tan();
    let trunk = band_mask(160, 120, &[(edge_u, edge_u + 80.0)]);
    let empty = Image::new(160, 120, 0u8);
    let config = PerceptionConfig {
        policy: PolicyConfig {
            clearance_distance_m: None,
            clearance_margin_m: MARGIN_03_M,
            memory_windows: 40,
            ..Default::default()
        },
        ..PerceptionConfig::default()
    };
    let mut state = PolicyState::new();
    let mut step =
        |mask: &Image<u8>| command_from_obstacle_mask(mask, 0.0, 0.0, &lens, &config, &mut state);
    // In view, twice: the live view decides, as without memory.
    for _ in 0..2 {
        let c = step(&trunk);
        assert_eq!(c.target_yaw_rad, 0.0, "{c:?}");
    }
    // Gone from the mask (blurred again, the robot not moved): once the
    // occupancy hold has let go of its columns, the remembered trunk
    // forbids the goal bearing and the robot dodges left.
    let dodges: Vec<f64> = (0..10).map(|_| step(&empty).target_yaw_rad).collect();
    assert!(dodges.iter().any(|&y| y > 0.0), "{dodges:?}");
    assert!(dodges.iter().all(|&y| y >= 0.0), "{dodges:?}");
    // Without memory the empty view is simply clear.
    let memoryless = PerceptionConfig {
        policy: PolicyConfig {
            memory_windows: 0,
            ..config.policy.clone()
        },
        ..config.clone()
    };
    let mut state = PolicyState::new();
    command_from_obstacle_mask(&trunk, 0.0, 0.0, &lens, &memoryless, &mut state);
    for _ in 0..10 {
        let c = command_from_obstacle_mask(&empty, 0.0, 0.0, &lens, &memoryless, &mut state);
        assert_eq!(c.target_yaw_rad, 0.0, "{c:?}");
    }
}
