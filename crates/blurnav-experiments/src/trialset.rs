//! The fixed, documented trial set every method flies.

use std::fmt;
use std::str::FromStr;

use blurnav_core::{ConfigError, check_positive};
use blurnav_eval::{BlurnavConfig, EvalError, TrialSpec};
use blurnav_focus::FocusMeasure;
use blurnav_scene::Scene;
use serde::{Deserialize, Serialize};

use crate::ExperimentError;

/// Trunk density levels of the benchmark, trunks per 100 m² of the fill
/// region (with the default 1 m minimum gap between trunk surfaces).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Density {
    /// 4 trunks per 100 m² (~6 trunks in the default 18 × 9 m fill region).
    Sparse,
    /// 8 trunks per 100 m², the scene generator's default (~13 trunks).
    Medium,
    /// 12 trunks per 100 m² (~19 trunks).
    Dense,
}

impl Density {
    /// Every level, sparse to dense.
    pub const ALL: [Density; 3] = [Density::Sparse, Density::Medium, Density::Dense];

    /// Trunks per 100 m².
    pub fn per_100m2(self) -> f64 {
        match self {
            Density::Sparse => 4.0,
            Density::Medium => 8.0,
            Density::Dense => 12.0,
        }
    }

    /// Name on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Density::Sparse => "sparse",
            Density::Medium => "medium",
            Density::Dense => "dense",
        }
    }
}

impl fmt::Display for Density {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Density {
    type Err = ExperimentError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Density::ALL
            .into_iter()
            .find(|d| d.name() == s)
            .ok_or_else(|| ExperimentError::Parse {
                what: "density",
                text: s.to_owned(),
                reason: "known: sparse, medium, dense".to_owned(),
            })
    }
}

/// How the trial set is drawn. Trial `i` flies forest `i mod forests`
/// with that forest's start/goal pair `i div forests`, so any prefix of
/// the set spreads over as many forests as possible.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialSetConfig {
    /// Number of trials. Default 100.
    pub trials: usize,
    /// Number of distinct seeded forests the trials cycle through. Default 10.
    pub forests: usize,
    /// Master seed of the set: forests, start/goal pairs and each trial's
    /// emulator seed derive from it by a counter-based hash. Default 2026.
    pub seed: u64,
    /// Starts are drawn with x in `[room_min_x + start_band_m[0],
    /// room_min_x + start_band_m[1]]`, goals mirrored from the far wall,
    /// metres. Default [1.0, 2.0].
    pub start_band_m: [f64; 2],
    /// Starts and goals keep this distance from the side walls, metres.
    /// Default 1.5.
    pub side_margin_m: f64,
}

impl Default for TrialSetConfig {
    fn default() -> Self {
        Self {
            trials: 100,
            forests: 10,
            seed: 2026,
            start_band_m: [1.0, 2.0],
            side_margin_m: 1.5,
        }
    }
}

impl TrialSetConfig {
    /// Check every field (relative names).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.trials == 0 {
            return Err(ConfigError::new("trials", "must be at least 1, got 0"));
        }
        if self.forests == 0 {
            return Err(ConfigError::new("forests", "must be at least 1, got 0"));
        }
        let [a, b] = self.start_band_m;
        if !(a.is_finite() && b.is_finite() && 0.0 < a && a <= b) {
            return Err(ConfigError::new(
                "start_band_m",
                format!("must satisfy 0 < start_band_m[0] ≤ start_band_m[1], got [{a}, {b}]"),
            ));
        }
        check_positive("side_margin_m", self.side_margin_m)
    }
}

/// One trial of the set.
#[derive(Debug, Clone)]
pub struct TrialCase {
    /// Index in the set (0-based).
    pub index: usize,
    /// Forest index.
    pub forest: usize,
    /// Start/goal pair index within the forest.
    pub pair: usize,
    /// Density level.
    pub density: Density,
    /// Scene, start, goal and seed.
    pub spec: TrialSpec,
}

/// SplitMix64 finaliser: a counter-based hash, so that every trial's
/// randomness depends only on (seed, indices), never on thread order.
/// Hand-written: six lines, and `rand` offers no stateless hash.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed and a list of counters.
pub fn derive_seed(seed: u64, counters: &[u64]) -> u64 {
    counters.iter().fold(mix64(seed), |h, &c| {
        mix64(h ^ mix64(c.wrapping_add(0x5851_F42D)))
    })
}

fn unit(seed: u64, k: u64) -> f64 {
    // 53 random bits → [0, 1).
    (mix64(seed ^ mix64(k)) >> 11) as f64 / (1u64 << 53) as f64
}

/// The trial set at `density`: `set.trials` trials over `set.forests`
/// forests generated from `config.scene` (its density replaced by the
/// level's). Each trial's scene is its forest with the trunks that come
/// within `config.trial.keep_out_radius_m` of the start or the goal
/// removed, so that a forest is the same for all its pairs. The same
/// arguments give the same set, always.
pub fn trial_set(
    config: &BlurnavConfig,
    set: &TrialSetConfig,
    density: Density,
) -> Result<Vec<TrialCase>, ExperimentError> {
    set.validate().map_err(|e| e.within("trial_set"))?;
    config.validate()?;
    let mut params = config.scene.clone();
    params.density_per_100m2 = density.per_100m2();
    let density_tag = density as u64;
    let forests: Vec<Scene> = (0..set.forests.min(set.trials))
        .map(|f| {
            Scene::generate(&params, derive_seed(set.seed, &[density_tag, f as u64, 0]))
                .map_err(|e| ExperimentError::from(EvalError::from(e)))
        })
        .collect::<Result<_, _>>()?;
    let (room_min, room_max) = forests
        .first()
        .map_or(([0.0, 0.0], config.scene.room_size_m), |s| {
            (s.room.min_xy_m, s.room.max_xy_m)
        });
    let [min_x, min_y] = room_min;
    let [max_x, max_y] = room_max;
    let ly = max_y - min_y;
    let [b0, b1] = set.start_band_m;
    let margin = set.side_margin_m;
    let keep_out = config.trial.keep_out_radius_m;
    let mut cases = Vec::with_capacity(set.trials);
    for index in 0..set.trials {
        let forest = index % forests.len();
        let pair = index / forests.len();
        let s = derive_seed(set.seed, &[density_tag, forest as u64, pair as u64 + 1]);
        let y_span = (ly - 2.0 * margin).max(0.0);
        let start = [
            min_x + b0 + (b1 - b0) * unit(s, 0),
            min_y + margin + y_span * unit(s, 1),
        ];
        let goal = [
            max_x - b0 - (b1 - b0) * unit(s, 2),
            min_y + margin + y_span * unit(s, 3),
        ];
        let mut scene = forests[forest].clone();
        scene.trunks.retain(|t| {
            [start, goal].iter().all(|c| {
                let d = (t.center_xy_m[0] - c[0]).hypot(t.center_xy_m[1] - c[1]);
                d - t.radius_m > keep_out
            })
        });
        cases.push(TrialCase {
            index,
            forest,
            pair,
            density,
            spec: TrialSpec {
                scene,
                start_xy_m: start,
                goal_xy_m: goal,
                start_yaw_rad: None,
                seed: mix64(s),
            },
        });
    }
    Ok(cases)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_set_is_fixed_spread_and_clear_of_start_and_goal() {
        let config = BlurnavConfig::default();
        let set = TrialSetConfig {
            trials: 12,
            ..TrialSetConfig::default()
        };
        let a = trial_set(&config, &set, Density::Medium).unwrap();
        let b = trial_set(&config, &set, Density::Medium).unwrap();
        assert_eq!(a.len(), 12);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.spec.start_xy_m, y.spec.start_xy_m);
            assert_eq!(x.spec.goal_xy_m, y.spec.goal_xy_m);
            assert_eq!(x.spec.seed, y.spec.seed);
            assert_eq!(x.spec.scene.trunks.len(), y.spec.scene.trunks.len());
        }
        // The first 10 trials fly 10 different forests; 10 and 11 reuse 0 and 1.
        assert_eq!((a[3].forest, a[3].pair), (3, 0));
        assert_eq!((a[11].forest, a[11].pair), (1, 1));
        assert_ne!(a[0].spec.seed, a[10].spec.seed);
        assert_ne!(a[0].spec.start_xy_m, a[10].spec.start_xy_m);
        for c in &a {
            let [sx, sy] = c.spec.start_xy_m;
            let [gx, gy] = c.spec.goal_xy_m;
            assert!(
                (1.0..=2.0).contains(&sx) && (22.0..=23.0).contains(&gx),
                "{sx} {gx}"
            );
            assert!((1.5..=8.5).contains(&sy) && (1.5..=8.5).contains(&gy));
            for t in &c.spec.scene.trunks {
                for p in [c.spec.start_xy_m, c.spec.goal_xy_m] {
                    let d = (t.center_xy_m[0] - p[0]).hypot(t.center_xy_m[1] - p[1]);
                    assert!(d - t.radius_m > config.trial.keep_out_radius_m);
                }
            }
        }
        // Denser levels have more trunks on average.
        let count = |d| -> usize {
            trial_set(&config, &set, d)
                .unwrap()
                .iter()
                .take(10)
                .map(|c| c.spec.scene.trunks.len())
                .sum()
        };
        assert!(count(Density::Sparse) < count(Density::Medium));
        assert!(count(Density::Medium) < count(Density::Dense));
    }

    #[test]
    fn bad_set_configs_name_the_field() {
        let config = BlurnavConfig::default();
        let bad = TrialSetConfig {
            forests: 0,
            ..TrialSetConfig::default()
        };
        let err = trial_set(&config, &bad, Density::Medium).unwrap_err();
        assert!(err.to_string().contains("trial_set.forests"), "{err}");
        assert!("thick".parse::<Density>().is_err());
        assert_eq!("dense".parse::<Density>().unwrap(), Density::Dense);
    }
}

/// Parse `WxH` (e.g. `160x120`) into pixels.
pub fn parse_resolution(text: &str) -> Result<(u32, u32), ExperimentError> {
    let err = |reason: &str| ExperimentError::Parse {
        what: "resolution",
        text: text.to_owned(),
        reason: reason.to_owned(),
    };
    let (w, h) = text
        .split_once(['x', 'X', '×'])
        .ok_or_else(|| err("expected WIDTHxHEIGHT, e.g. 640x480"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| err("width is not a whole number"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| err("height is not a whole number"))?;
    if w < 32 || h < 32 {
        return Err(err(
            "both sides must be at least 32 px (one sharpness window)",
        ));
    }
    Ok((w, h))
}

/// `config` at `width × height` pixels with the same sensor (so the same
/// field of view and optics; the pixels grow) and the principal point at
/// the new image centre. A local-variance focus window is scaled with the
/// width (32 px with stride 8 at 640 px → 8 px with stride 2 at 160 px),
/// so that it covers the same angle.
pub fn with_resolution(config: &BlurnavConfig, width_px: u32, height_px: u32) -> BlurnavConfig {
    let mut c = config.clone();
    let scale = f64::from(width_px) / f64::from(config.camera.width_px);
    c.camera.width_px = width_px;
    c.camera.height_px = height_px;
    c.camera.principal_point_px = None;
    if let FocusMeasure::LocalVariance {
        window_px,
        stride_px,
    } = config.perception.measure
    {
        let window_px = ((f64::from(window_px) * scale).round() as u32).max(4);
        let stride_px = ((f64::from(stride_px) * scale).round() as u32).clamp(1, window_px);
        c.perception.measure = FocusMeasure::LocalVariance {
            window_px,
            stride_px,
        };
    }
    c
}

#[cfg(test)]
mod resolution_tests {
    use super::*;

    #[test]
    fn resolutions_parse() {
        assert_eq!(parse_resolution("160x120").unwrap(), (160, 120));
        assert_eq!(parse_resolution("640×480").unwrap(), (640, 480));
        for bad in ["640", "ax4", "16x12", "640x-1"] {
            assert!(parse_resolution(bad).is_err(), "{bad}");
        }
        let c = with_resolution(&BlurnavConfig::default(), 160, 120);
        assert_eq!((c.camera.width_px, c.camera.height_px), (160, 120));
        assert_eq!(c.camera.sensor_width_m, 0.036);
        assert_eq!(
            c.perception.measure,
            FocusMeasure::LocalVariance {
                window_px: 8,
                stride_px: 2
            }
        );
        c.validate().unwrap();
    }
}
