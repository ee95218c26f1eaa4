//! What a builder tells `blurnav design`: the robot, the camera, the
//! lenses on offer, the forest, the candidates to search and the
//! closed-loop check. Plain serde structs in named parts; `Default` is the
//! one source of the defaults and each field's doc comment states it.

use std::path::PathBuf;

use blurnav_core::{ConfigError, DocumentedFields, check_non_negative, check_positive};
use blurnav_esim::SensorPreset;
use blurnav_experiments::Density;
use serde::{Deserialize, Serialize};

use crate::camera::{Camera, SensorModel};
use crate::error::DesignError;

/// Standard gravity, m/s² (the lateral-acceleration default below).
const GRAVITY_M_S2: f64 = 9.80665;

/// A design request: everything `blurnav design` reads from `--config
/// design.toml` (or from its flags). Missing parts and fields take their
/// defaults; unknown ones are an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DesignSpec {
    /// `[robot]`: size, speed and manoeuvring limits.
    pub robot: RobotSpec,
    /// `[camera]`: the event sensor.
    pub camera: CameraSpec,
    /// `[forest]`: where the robot flies.
    pub forest: ForestSpec,
    /// `[search]`: the focus distances, windows and stops to try.
    pub search: SearchSpec,
    /// `[criteria]`: the thresholds of the physics stage.
    pub criteria: Criteria,
    /// `[closed_loop]`: the flights that check the ranking.
    pub closed_loop: ClosedLoopSpec,
    /// `[[lenses]]`: the lenses the builder can buy. Default: a
    /// 35 mm-class set, 25 mm f/1.4, 35 mm f/1.6 (the paper's) and
    /// 50 mm f/1.8.
    pub lenses: Vec<LensOption>,
}

impl Default for DesignSpec {
    fn default() -> Self {
        Self {
            robot: RobotSpec::default(),
            camera: CameraSpec::default(),
            forest: ForestSpec::default(),
            search: SearchSpec::default(),
            criteria: Criteria::default(),
            closed_loop: ClosedLoopSpec::default(),
            lenses: vec![
                LensOption::fixed(25.0, 1.4),
                LensOption::fixed(35.0, 1.6),
                LensOption::fixed(50.0, 1.8),
            ],
        }
    }
}

/// How the robot gets out of an obstacle's way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Avoidance {
    /// Sidestep at cruise speed (what blurnav's policy does).
    #[default]
    Dodge,
    /// Brake to a stop.
    Stop,
    /// Whichever needs less distance.
    Either,
}

/// The `[robot]` part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSpec {
    /// Radius of the sphere that holds the robot, m. Default 0.25.
    pub radius_m: f64,
    /// Cruise (forward) speed, m/s. Default 1.5.
    pub speed_m_s: f64,
    /// Perception and command rate, Hz. Default 20.
    pub control_rate_hz: f64,
    /// Time from the end of an event window to the vehicle's acceleration
    /// following the command (perception, control, attitude lag), s.
    /// Default 0.05 (the simulated quadrotor's attitude time constant).
    pub reaction_time_s: f64,
    /// Largest lateral acceleration, m/s². Default 5.36 (g·tan 0.5 rad, the
    /// simulated quadrotor's tilt limit).
    pub max_lateral_accel_m_s2: f64,
    /// Largest lateral speed while dodging, m/s. Default 1.0 (the
    /// policy's `max_lateral_speed_mps`).
    pub max_lateral_speed_m_s: f64,
    /// Largest braking deceleration, m/s² (used when `avoidance` is `stop`
    /// or `either`). Default 5.36.
    pub max_braking_m_s2: f64,
    /// Clearance kept beside an obstacle on top of the radius, m; the
    /// reaction model dodges by it and the flights fly the policy with it.
    /// Default 0.05, the margin the design model and its checks were built
    /// with. The benchmark's policy has since kept 0.15
    /// (`clearance_margin_m`); at 0.15 the field-of-view criterion (two
    /// robot corridors across the view at Z_f) would reject the paper's
    /// 35 mm lens (a 1.54 m view against 1.60 m) that the closed loop
    /// flies with that margin.
    pub clearance_margin_m: f64,
    /// How the robot avoids: `dodge`, `stop` or `either`. Default `dodge`.
    pub avoidance: Avoidance,
}

impl Default for RobotSpec {
    fn default() -> Self {
        let accel = GRAVITY_M_S2 * 0.5_f64.tan();
        Self {
            radius_m: 0.25,
            speed_m_s: 1.5,
            control_rate_hz: 20.0,
            reaction_time_s: 0.05,
            max_lateral_accel_m_s2: (accel * 100.0).round() / 100.0,
            max_lateral_speed_m_s: 1.0,
            max_braking_m_s2: (accel * 100.0).round() / 100.0,
            clearance_margin_m: 0.05,
            avoidance: Avoidance::Dodge,
        }
    }
}

impl RobotSpec {
    /// Every field in range; names relative (`speed_m_s`).
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("radius_m", self.radius_m)?;
        check_positive("speed_m_s", self.speed_m_s)?;
        check_positive("control_rate_hz", self.control_rate_hz)?;
        check_non_negative("reaction_time_s", self.reaction_time_s)?;
        check_positive("max_lateral_accel_m_s2", self.max_lateral_accel_m_s2)?;
        check_positive("max_lateral_speed_m_s", self.max_lateral_speed_m_s)?;
        check_positive("max_braking_m_s2", self.max_braking_m_s2)?;
        check_non_negative("clearance_margin_m", self.clearance_margin_m)?;
        Ok(())
    }

    /// Control period, s.
    pub fn control_period_s(&self) -> f64 {
        1.0 / self.control_rate_hz
    }
}

/// The `[camera]` part: a sensor preset, any of whose numbers can be
/// overridden.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct CameraSpec {
    /// Sensor preset: paper-sim, dvxplorer, dvxplorer-lite,
    /// dvxplorer-micro, davis346, imx636. Default `paper-sim` (the paper's
    /// simulated 640×480 camera, 56.25 µm pixels, DVXplorer noise).
    pub sensor: SensorModel,
    /// Pixel pitch, µm; unset = the preset's.
    pub pixel_pitch_um: Option<f64>,
    /// Resolution `[width, height]`, px; unset = the preset's.
    pub resolution_px: Option<[u32; 2]>,
    /// Emulator noise preset (ideal, v2e-clean, v2e-noisy, dvxplorer,
    /// davis346) the closed loop flies with; unset = the sensor's.
    pub noise: Option<SensorPreset>,
    /// Background activity (shot + leak), Hz per pixel, for the physics
    /// stage; unset = the noise preset's.
    pub background_rate_hz: Option<f64>,
    /// Fraction of hot pixels; unset = the noise preset's.
    pub hot_pixel_fraction: Option<f64>,
    /// Rate of a hot pixel, Hz; unset = the noise preset's.
    pub hot_pixel_rate_hz: Option<f64>,
}

impl Default for CameraSpec {
    fn default() -> Self {
        Self {
            sensor: SensorModel::PaperSim,
            pixel_pitch_um: None,
            resolution_px: None,
            noise: None,
            background_rate_hz: None,
            hot_pixel_fraction: None,
            hot_pixel_rate_hz: None,
        }
    }
}

impl CameraSpec {
    /// The camera with every override applied.
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the bad field (relative, `pixel_pitch_um`).
    pub fn resolve(&self) -> Result<Camera, ConfigError> {
        let pitch = self
            .pixel_pitch_um
            .unwrap_or_else(|| self.sensor.pixel_pitch_um());
        check_positive("pixel_pitch_um", pitch)?;
        let [w, h] = self
            .resolution_px
            .unwrap_or_else(|| self.sensor.resolution_px());
        if w < 32 || h < 32 {
            return Err(ConfigError::new(
                "resolution_px",
                format!("both sides must be at least 32 px (one sharpness cell), got [{w}, {h}]"),
            ));
        }
        let preset = self.noise.unwrap_or_else(|| self.sensor.noise());
        let (bg, hot, hot_hz) = Camera::noise_of(preset);
        let camera = Camera {
            name: self.sensor.name().to_owned(),
            pixel_pitch_um: pitch,
            width_px: w,
            height_px: h,
            noise_preset: preset,
            background_rate_hz: self.background_rate_hz.unwrap_or(bg),
            hot_pixel_fraction: self.hot_pixel_fraction.unwrap_or(hot),
            hot_pixel_rate_hz: self.hot_pixel_rate_hz.unwrap_or(hot_hz),
        };
        check_non_negative("background_rate_hz", camera.background_rate_hz)?;
        let f = camera.hot_pixel_fraction;
        if !(f.is_finite() && (0.0..=1.0).contains(&f)) {
            return Err(ConfigError::new(
                "hot_pixel_fraction",
                format!("must be in [0, 1], got {f}"),
            ));
        }
        check_non_negative("hot_pixel_rate_hz", camera.hot_pixel_rate_hz)?;
        Ok(camera)
    }
}

/// One `[[lenses]]` entry: a fixed focal length, or a zoom/continuous
/// range tried every `focal_step_mm`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct LensOption {
    /// Focal length, mm (a prime lens). Default 35.
    pub focal_mm: Option<f64>,
    /// Focal-length range `[min, max]`, mm, instead of `focal_mm`.
    pub focal_range_mm: Option<[f64; 2]>,
    /// Step through `focal_range_mm`, mm. Default 5.
    pub focal_step_mm: f64,
    /// Widest aperture (smallest f-number) of the lens. Default 1.6.
    pub min_f_number: f64,
}

impl Default for LensOption {
    fn default() -> Self {
        Self::fixed(35.0, 1.6)
    }
}

impl LensOption {
    /// A prime lens.
    pub fn fixed(focal_mm: f64, min_f_number: f64) -> Self {
        Self {
            focal_mm: Some(focal_mm),
            focal_range_mm: None,
            focal_step_mm: 5.0,
            min_f_number,
        }
    }

    /// The focal lengths this option offers, mm.
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the bad field (relative).
    pub fn focal_lengths_mm(&self) -> Result<Vec<f64>, ConfigError> {
        check_positive("min_f_number", self.min_f_number)?;
        match (self.focal_mm, self.focal_range_mm) {
            (Some(_), Some(_)) => Err(ConfigError::new(
                "focal_range_mm",
                "give either focal_mm or focal_range_mm, not both",
            )),
            (Some(f), None) => {
                check_positive("focal_mm", f)?;
                Ok(vec![f])
            }
            (None, Some([lo, hi])) => {
                check_positive("focal_range_mm[0]", lo)?;
                check_positive("focal_step_mm", self.focal_step_mm)?;
                if !(hi.is_finite() && hi >= lo) {
                    return Err(ConfigError::new(
                        "focal_range_mm[1]",
                        format!("must be at least focal_range_mm[0] ({lo}), got {hi}"),
                    ));
                }
                let n = ((hi - lo) / self.focal_step_mm + 1e-9).floor() as usize;
                if n > 1000 {
                    return Err(ConfigError::new(
                        "focal_step_mm",
                        format!("gives {n} focal lengths; at most 1000"),
                    ));
                }
                Ok((0..=n)
                    .map(|i| lo + i as f64 * self.focal_step_mm)
                    .collect())
            }
            (None, None) => Err(ConfigError::new(
                "focal_mm",
                "give focal_mm or focal_range_mm",
            )),
        }
    }
}

/// `35:1.6` (a prime: focal length mm, widest f-number) or `20-50:2.0`
/// (a range tried every 5 mm), as `blurnav design --lens` takes it.
impl std::str::FromStr for LensOption {
    type Err = ConfigError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = |why: &str| {
            ConfigError::new(
                "lenses",
                format!(
                    "cannot parse lens {s:?} ({why}); write FOCAL_MM:MIN_F_NUMBER or MIN-MAX:MIN_F_NUMBER, e.g. 35:1.6"
                ),
            )
        };
        let (focal, n) = s.split_once(':').ok_or_else(|| bad("no `:`"))?;
        let n: f64 = n.trim().parse().map_err(|_| bad("f-number"))?;
        let num = |t: &str| t.trim().parse::<f64>().map_err(|_| bad("focal length"));
        let lens = match focal.split_once('-') {
            Some((lo, hi)) => LensOption {
                focal_mm: None,
                focal_range_mm: Some([num(lo)?, num(hi)?]),
                ..LensOption::fixed(0.0, n)
            },
            None => LensOption::fixed(num(focal)?, n),
        };
        lens.focal_lengths_mm()?;
        Ok(lens)
    }
}

/// The `[forest]` part.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct ForestSpec {
    /// Benchmark density level: sparse (4), medium (8), dense (12 trunks
    /// per 100 m²). Default `medium`. The closed loop flies this level.
    pub density: Density,
    /// Trunks per 100 m², overriding `density` in the physics stage (the
    /// closed loop flies the nearest level). Unset by default.
    pub trunks_per_100m2: Option<f64>,
    /// Trunk radius range `[min, max]`, m. Default [0.10, 0.25] (the
    /// scene generator's).
    pub trunk_radius_range_m: [f64; 2],
    /// A scene file (`blurnav` scene TOML) whose trunks give the density
    /// and radii instead. Unset by default.
    pub scene: Option<PathBuf>,
}

impl Default for ForestSpec {
    fn default() -> Self {
        Self {
            density: Density::Medium,
            trunks_per_100m2: None,
            trunk_radius_range_m: [0.10, 0.25],
            scene: None,
        }
    }
}

/// The forest as the physics stage uses it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Forest {
    /// Trunks per 100 m².
    pub trunks_per_100m2: f64,
    /// Radius range, m.
    pub trunk_radius_range_m: [f64; 2],
    /// The benchmark level the closed loop flies.
    pub level: Density,
}

impl Forest {
    /// Mean distance between neighbouring trunks, m: `1/√ρ`.
    pub fn trunk_spacing_m(&self) -> f64 {
        (100.0 / self.trunks_per_100m2).sqrt()
    }
}

impl ForestSpec {
    /// The forest: from the scene file if one is named, else from the
    /// density and radii.
    ///
    /// # Errors
    ///
    /// A field out of range, or a scene file that cannot be loaded.
    pub fn resolve(&self) -> Result<Forest, DesignError> {
        let (density, radii) = match &self.scene {
            Some(path) => {
                let scene = blurnav_scene::Scene::load(path).map_err(|e| DesignError::Scene {
                    path: path.clone(),
                    reason: e.to_string(),
                })?;
                let [x0, y0] = scene.room.min_xy_m;
                let [x1, y1] = scene.room.max_xy_m;
                let area = (x1 - x0) * (y1 - y0);
                if scene.trunks.is_empty() || area <= 0.0 {
                    return Err(DesignError::Scene {
                        path: path.clone(),
                        reason: "has no trunks (nothing to design against)".to_owned(),
                    });
                }
                let (lo, hi) = scene
                    .trunks
                    .iter()
                    .fold((f64::MAX, 0.0_f64), |(lo, hi), t| {
                        (lo.min(t.radius_m), hi.max(t.radius_m))
                    });
                (scene.trunks.len() as f64 * 100.0 / area, [lo, hi])
            }
            None => (
                self.trunks_per_100m2
                    .unwrap_or_else(|| self.density.per_100m2()),
                self.trunk_radius_range_m,
            ),
        };
        check_positive("forest.trunks_per_100m2", density)?;
        check_positive("forest.trunk_radius_range_m[0]", radii[0])?;
        if !(radii[1].is_finite() && radii[1] >= radii[0]) {
            return Err(ConfigError::new(
                "forest.trunk_radius_range_m[1]",
                format!(
                    "must be at least the minimum ({}), got {}",
                    radii[0], radii[1]
                ),
            )
            .into());
        }
        let level = Density::ALL
            .into_iter()
            .min_by(|a, b| {
                (a.per_100m2() - density)
                    .abs()
                    .total_cmp(&(b.per_100m2() - density).abs())
            })
            .unwrap_or(Density::Medium);
        let level = if self.scene.is_none() && self.trunks_per_100m2.is_none() {
            self.density
        } else {
            level
        };
        Ok(Forest {
            trunks_per_100m2: density,
            trunk_radius_range_m: radii,
            level,
        })
    }
}

/// The `[search]` part: the grid of candidates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct SearchSpec {
    /// Focus distances Z_f to try, m. Default 0.75 to 5 m (0.25 m steps to
    /// 2.5 m, then 3, 3.5, 4, 5).
    pub focus_distances_m: Vec<f64>,
    /// Event windows ΔT to try, ms. Default [0.25, 0.5, 1, 2, 4].
    pub windows_ms: Vec<f64>,
    /// f-numbers each lens is also tried at, when its widest aperture
    /// allows (stopping down deepens the in-focus band). Default
    /// [2.0, 2.8, 4.0].
    pub f_stops: Vec<f64>,
}

impl Default for SearchSpec {
    fn default() -> Self {
        Self {
            focus_distances_m: vec![
                0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 3.0, 3.5, 4.0, 5.0,
            ],
            windows_ms: vec![0.25, 0.5, 1.0, 2.0, 4.0],
            f_stops: vec![2.0, 2.8, 4.0],
        }
    }
}

impl SearchSpec {
    /// Non-empty lists of finite positive numbers; names relative.
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the list and the entry.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, list) in [
            ("focus_distances_m", &self.focus_distances_m),
            ("windows_ms", &self.windows_ms),
        ] {
            if list.is_empty() {
                return Err(ConfigError::new(name, "must list at least one value"));
            }
        }
        for (name, list) in [
            ("focus_distances_m", &self.focus_distances_m),
            ("windows_ms", &self.windows_ms),
            ("f_stops", &self.f_stops),
        ] {
            for (i, v) in list.iter().enumerate() {
                check_positive(&format!("{name}[{i}]"), *v)?;
            }
        }
        Ok(())
    }
}

/// The `[criteria]` part: thresholds of the physics stage
/// (see [`physics`](crate::physics) for the model each enters).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct Criteria {
    /// Blur criterion: a point is in focus when its circle of confusion
    /// (diameter) is at most this many pixels. Default 1.0.
    pub blur_criterion_px: f64,
    /// Motion-blur limit (Remark 2): an in-band obstacle's texture may move
    /// at most this many pixels during one window. Default 1.0.
    pub max_smear_px: f64,
    /// Noise floor (Remark 3): signal events a 32×32 cell on an in-band
    /// obstacle must hold per window. Default 4.
    pub min_signal_events_per_cell: f64,
    /// Noise floor (Remark 3): signal over noise events in such a cell.
    /// Default 3.
    pub min_snr: f64,
    /// Events per pixel per pixel of image motion on sharp bark texture
    /// (the event model's one constant). Default 0.1.
    pub texture_events_per_px: f64,
    /// The view at Z_f must be this many robot corridors
    /// (2·(radius + clearance)) wide. Default 2.
    pub view_width_factor: f64,
    /// An obstacle must stay in the in-focus band for this many control
    /// periods while the robot closes in. Default 2.
    pub min_windows_in_band: f64,
    /// Side of the sharpness cell, px. Default 32 (the paper's).
    pub cell_px: u32,
    /// Distance behind the focus at which the background is judged, m;
    /// unset = the mean trunk spacing 1/√density (the next trunk behind
    /// the one in focus). Default unset.
    pub background_gap_m: Option<f64>,
}

impl Default for Criteria {
    fn default() -> Self {
        Self {
            blur_criterion_px: 1.0,
            max_smear_px: 1.0,
            min_signal_events_per_cell: 4.0,
            min_snr: 3.0,
            texture_events_per_px: 0.1,
            view_width_factor: 2.0,
            min_windows_in_band: 2.0,
            cell_px: 32,
            background_gap_m: None,
        }
    }
}

impl Criteria {
    /// Every field in range; names relative.
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("blur_criterion_px", self.blur_criterion_px)?;
        check_positive("max_smear_px", self.max_smear_px)?;
        check_non_negative(
            "min_signal_events_per_cell",
            self.min_signal_events_per_cell,
        )?;
        check_non_negative("min_snr", self.min_snr)?;
        check_positive("texture_events_per_px", self.texture_events_per_px)?;
        check_non_negative("view_width_factor", self.view_width_factor)?;
        check_non_negative("min_windows_in_band", self.min_windows_in_band)?;
        if self.cell_px == 0 {
            return Err(ConfigError::new("cell_px", "must be at least 1, got 0"));
        }
        if let Some(g) = self.background_gap_m {
            check_positive("background_gap_m", g)?;
        }
        Ok(())
    }
}

/// The `[closed_loop]` part: which candidates fly, and how often.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct ClosedLoopSpec {
    /// Best candidates to fly (distinct optics, each at its best window);
    /// 0 skips the closed loop. Default 3.
    pub candidates: usize,
    /// Trials per candidate, the same trials for every row. Default 20.
    pub trials: usize,
    /// Distinct seeded forests the trials cycle through. Default 10.
    pub forests: usize,
    /// Seed of the trial set (the benchmark's `--seed`). Default 2026.
    pub trial_seed: u64,
    /// Fly the paper's optics (35 mm, f/1.6, Z_f 1.5 m, 1 ms) on the same
    /// sensor and trials as a reference row. Default true.
    pub reference: bool,
    /// Fly at this resolution `[width, height]` on the same sensor (the
    /// pixels grow, the optics stay); unset = the camera's. Default unset.
    pub resolution_px: Option<[u32; 2]>,
    /// Give up a trial after this much simulated time, s. Default 40.
    pub time_limit_s: f64,
}

impl Default for ClosedLoopSpec {
    fn default() -> Self {
        Self {
            candidates: 3,
            trials: 20,
            forests: 10,
            trial_seed: 2026,
            reference: true,
            resolution_px: None,
            time_limit_s: 40.0,
        }
    }
}

impl DesignSpec {
    /// Every part in range; field names are full dotted paths
    /// (`robot.speed_m_s`).
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the first bad field.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.robot.validate().map_err(|e| e.within("robot"))?;
        self.camera.resolve().map_err(|e| e.within("camera"))?;
        self.search.validate().map_err(|e| e.within("search"))?;
        self.criteria.validate().map_err(|e| e.within("criteria"))?;
        if self.lenses.is_empty() {
            return Err(ConfigError::new("lenses", "must list at least one lens"));
        }
        for (i, lens) in self.lenses.iter().enumerate() {
            lens.focal_lengths_mm()
                .map_err(|e| e.within(&format!("lenses[{i}]")))?;
        }
        if self.closed_loop.candidates > 0 && self.closed_loop.trials == 0 {
            return Err(ConfigError::new(
                "closed_loop.trials",
                "must be at least 1 when closed_loop.candidates > 0",
            ));
        }
        if self.closed_loop.forests == 0 {
            return Err(ConfigError::new(
                "closed_loop.forests",
                "must be at least 1",
            ));
        }
        check_positive("closed_loop.time_limit_s", self.closed_loop.time_limit_s)?;
        Ok(())
    }

    /// Parse TOML text. `origin` names the source in errors.
    ///
    /// # Errors
    ///
    /// [`DesignError::Parse`] naming the origin and the field, or the
    /// first field [`validate`](Self::validate) rejects.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, DesignError> {
        let spec: DesignSpec = toml::from_str(text).map_err(|e| DesignError::Parse {
            origin: origin.to_owned(),
            reason: e.to_string(),
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// Parse JSON text (what the Python binding passes). `origin` names
    /// the source in errors.
    ///
    /// # Errors
    ///
    /// As [`from_toml_str`](Self::from_toml_str).
    pub fn from_json_str(text: &str, origin: &str) -> Result<Self, DesignError> {
        let spec: DesignSpec = serde_json::from_str(text).map_err(|e| DesignError::Parse {
            origin: origin.to_owned(),
            reason: e.to_string(),
        })?;
        spec.validate()?;
        Ok(spec)
    }

    /// Read a TOML design file.
    ///
    /// # Errors
    ///
    /// [`DesignError::Io`] if it cannot be read, else as
    /// [`from_toml_str`](Self::from_toml_str).
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Self, DesignError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| DesignError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::from_toml_str(&text, &path.display().to_string())
    }

    /// The defaults as TOML, each field's documentation above it.
    pub fn defaults_toml() -> String {
        let text = toml::to_string(&DesignSpec::default()).unwrap_or_default();
        blurnav_core::document_toml(&text, |section, key| match section {
            "robot" => RobotSpec::get_field_docs(key).ok(),
            "camera" => CameraSpec::get_field_docs(key).ok(),
            "forest" => ForestSpec::get_field_docs(key).ok(),
            "search" => SearchSpec::get_field_docs(key).ok(),
            "criteria" => Criteria::get_field_docs(key).ok(),
            "closed_loop" => ClosedLoopSpec::get_field_docs(key).ok(),
            "lenses" => LensOption::get_field_docs(key).ok(),
            _ => None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_through_their_documented_toml() {
        let text = DesignSpec::defaults_toml();
        assert!(
            text.contains("# Cruise (forward) speed, m/s. Default 1.5."),
            "{text}"
        );
        let back = DesignSpec::from_toml_str(&text, "defaults").unwrap();
        assert_eq!(back, DesignSpec::default());
        assert!((RobotSpec::default().max_lateral_accel_m_s2 - 5.36).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_name_their_field() {
        let field = |text: &str| match DesignSpec::from_toml_str(text, "t") {
            Err(DesignError::Config(e)) => e.field,
            Err(DesignError::Parse { reason, .. }) => reason,
            other => panic!("expected an error, got {other:?}"),
        };
        assert_eq!(field("[robot]\nspeed_m_s = -1.5"), "robot.speed_m_s");
        assert_eq!(field("[robot]\nradius_m = 0"), "robot.radius_m");
        assert_eq!(
            field("[camera]\npixel_pitch_um = 0"),
            "camera.pixel_pitch_um"
        );
        assert_eq!(field("[search]\nwindows_ms = []"), "search.windows_ms");
        assert_eq!(
            field("[[lenses]]\nfocal_mm = 35.0\nmin_f_number = -2"),
            "lenses[0].min_f_number"
        );
        assert_eq!(field("lenses = []"), "lenses");
        let unknown = field("[camera]\nsensor = \"dvxplorer-max\"");
        assert!(
            unknown.contains("dvxplorer-max") && unknown.contains("sensor"),
            "{unknown}"
        );
        let typo = field("[robot]\nspeed = 2.0");
        assert!(typo.contains("speed"), "{typo}");
    }

    #[test]
    fn zoom_ranges_expand_and_forest_levels_follow_density() {
        let zoom = LensOption {
            focal_mm: None,
            focal_range_mm: Some([20.0, 40.0]),
            focal_step_mm: 10.0,
            min_f_number: 2.0,
        };
        assert_eq!(zoom.focal_lengths_mm().unwrap(), vec![20.0, 30.0, 40.0]);
        assert_eq!(
            "35:1.6".parse::<LensOption>().unwrap(),
            LensOption::fixed(35.0, 1.6)
        );
        let range: LensOption = "20-40:2".parse().unwrap();
        assert_eq!(
            range.focal_lengths_mm().unwrap(),
            vec![20.0, 25.0, 30.0, 35.0, 40.0]
        );
        assert!("35".parse::<LensOption>().is_err());
        assert_eq!(
            "0-35:1.6".parse::<LensOption>().unwrap_err().field,
            "focal_range_mm[0]"
        );
        assert_eq!("-35:1.6".parse::<LensOption>().unwrap_err().field, "lenses");
        let forest = ForestSpec {
            trunks_per_100m2: Some(11.0),
            ..ForestSpec::default()
        }
        .resolve()
        .unwrap();
        assert_eq!(forest.level, Density::Dense);
        assert!((ForestSpec::default().resolve().unwrap().trunk_spacing_m() - 3.5355).abs() < 1e-4);
    }
}
