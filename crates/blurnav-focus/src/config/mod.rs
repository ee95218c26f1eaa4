use blurnav_core::{ConfigError, RobotConfig, check_finite, check_non_negative, check_positive};
use documented::DocumentedFields;
use serde::{Deserialize, Serialize};

mod legacy;

/// How the event frame `E` (per-pixel |p| counts) becomes a sharpness map `F`.
///
/// Every measure is evaluated on a grid of windows: sample `(i, j)` covers the
/// `window_px × window_px` square of pixels starting at
/// `(i·stride_px + o, j·stride_px + o)` with `o = ⌊(stride_px − window_px)/2⌋`
/// (so the window is centred on its `stride_px` cell; with `stride_px = 1` this
/// is OpenCV's anchor convention), clipped to the image: at the borders the
/// statistic is taken over the pixels that lie inside (no padding).
///
/// In TOML: `[perception.measure]` with `kind = "local_variance"`,
/// `window_px = 32`, `stride_px = 8`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum FocusMeasure {
    /// The paper's measure (§2.2): sliding-window variance of `E`,
    /// `F = ⟨E²⟩ − ⟨E⟩²` over the window, from integral images of `E` and
    /// `E²` (O(1) per sample). Units (events/px)². `stride_px = 1` gives the
    /// dense per-pixel map; a coarser stride samples the same sliding window.
    LocalVariance {
        /// Window side, pixels (paper: 32).
        window_px: u32,
        /// Distance between samples, pixels (1 = every pixel; ≤ `window_px`).
        stride_px: u32,
    },
    /// Variance on a grid of non-overlapping `tile_px` tiles (the sliding
    /// variance sampled with stride = window).
    TiledVariance {
        /// Tile side, pixels.
        tile_px: u32,
    },
    /// Event rate: mean count per pixel in the window, `F = ⟨E⟩`
    /// (events/px per time window). Blind to structure, a baseline.
    EventRate {
        /// Window side, pixels.
        window_px: u32,
        /// Distance between samples, pixels (≤ `window_px`).
        stride_px: u32,
    },
    /// Laplacian energy: `F = ⟨(∇²E)²⟩` with the 4-neighbour Laplacian
    /// `∇²E = 4E(x,y) − E(x±1,y) − E(x,y±1)` (borders replicated). Units events²/px.
    LaplacianEnergy {
        /// Window side, pixels.
        window_px: u32,
        /// Distance between samples, pixels (≤ `window_px`).
        stride_px: u32,
    },
    /// Tenengrad (gradient energy): `F = ⟨Gx² + Gy²⟩` with 3×3 Sobel
    /// gradients of `E` (borders replicated). Units events²/px.
    Tenengrad {
        /// Window side, pixels.
        window_px: u32,
        /// Distance between samples, pixels (≤ `window_px`).
        stride_px: u32,
    },
}

impl Default for FocusMeasure {
    fn default() -> Self {
        Self::LocalVariance {
            window_px: 32,
            stride_px: 8,
        }
    }
}

impl FocusMeasure {
    /// `(window_px, stride_px)` of the sampling grid.
    pub fn window_and_stride_px(&self) -> (u32, u32) {
        match *self {
            Self::LocalVariance {
                window_px,
                stride_px,
            }
            | Self::EventRate {
                window_px,
                stride_px,
            }
            | Self::LaplacianEnergy {
                window_px,
                stride_px,
            }
            | Self::Tenengrad {
                window_px,
                stride_px,
            } => (window_px, stride_px),
            Self::TiledVariance { tile_px } => (tile_px, tile_px),
        }
    }

    /// Field-relative validation (`window_px`, `stride_px`, `tile_px`).
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] for a zero size or a stride beyond the window.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Self::TiledVariance { tile_px } = *self {
            if tile_px == 0 {
                return Err(ConfigError::new("tile_px", "must be at least 1, got 0"));
            }
            return Ok(());
        }
        let (window_px, stride_px) = self.window_and_stride_px();
        if window_px == 0 {
            return Err(ConfigError::new("window_px", "must be at least 1, got 0"));
        }
        if stride_px == 0 || stride_px > window_px {
            return Err(ConfigError::new(
                "stride_px",
                format!("must be in 1..=window_px ({window_px}), got {stride_px}"),
            ));
        }
        Ok(())
    }
}

/// The adaptive threshold that splits the sharpness map into near (sharp,
/// above) and far (blurred, below); see [`ThresholdConfig`] for the floor
/// beside it.
///
/// In TOML: `{ kind = "otsu" }` or `{ kind = "mean_std", k = 2.0 }`, written
/// flat inside `[perception.threshold]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ThresholdRule {
    /// Otsu's method (the default): the split that maximises the between-class variance
    /// of the map's values (256-bin histogram over [min, max]).
    #[default]
    Otsu,
    /// `mean + k·σ` of the map's values (population σ).
    MeanStd {
        /// Number of standard deviations above the mean (dimensionless).
        k: f64,
    },
    /// The `p`-th percentile of the map's values (nearest rank).
    Percentile {
        /// Percentile in [0, 100].
        p: f64,
    },
}

impl ThresholdRule {
    /// Field-relative validation (`k`, `p`).
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] for a non-finite `k` or a `p` outside [0, 100].
    pub fn validate(&self) -> Result<(), ConfigError> {
        match *self {
            Self::Otsu => Ok(()),
            Self::MeanStd { k } => check_finite("k", k),
            Self::Percentile { p } => {
                if p.is_finite() && (0.0..=100.0).contains(&p) {
                    Ok(())
                } else {
                    Err(ConfigError::new(
                        "p",
                        format!("must be in [0, 100], got {p}"),
                    ))
                }
            }
        }
    }
}

/// The threshold part (`[perception.threshold]`): the adaptive rule and
/// its absolute floor. A sample is an obstacle when
/// `F > max(rule's threshold, min_sharpness)`.
///
/// In TOML the rule's fields sit beside the floor:
/// `[perception.threshold]` with `kind = "mean_std"`, `k = 2.0`,
/// `min_sharpness = 0.01`; `kind` defaults to `"otsu"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(try_from = "ThresholdTable", into = "ThresholdTable")]
pub struct ThresholdConfig {
    /// Adaptive threshold rule. Default Otsu.
    pub rule: ThresholdRule,
    /// Absolute floor on sharpness for a sample to count as an obstacle, in
    /// the measure's units. Default 0.01 (events/px)²: a 32×32 window needs
    /// about 10 events (≈1 % of its pixels) to pass, far above a noise floor of
    /// ~1e-3 events/px per ms. Without it the adaptive threshold splits pure
    /// noise into "obstacles". For Laplacian energy or Tenengrad use ~20× more.
    pub min_sharpness: f64,
}

impl Default for ThresholdConfig {
    fn default() -> Self {
        Self {
            rule: ThresholdRule::default(),
            min_sharpness: 0.01,
        }
    }
}

impl ThresholdConfig {
    /// Field-relative validation (`k`, `p`, `min_sharpness`).
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the first field that fails.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.rule.validate()?;
        check_non_negative("min_sharpness", self.min_sharpness)
    }
}

/// `[perception.threshold]` as written: the rule's tag and parameters
/// flattened beside the floor (serde's `flatten` cannot be combined with
/// `deny_unknown_fields`, so the table is spelled out here).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ThresholdTable {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    kind: Option<ThresholdKind>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    k: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    p: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) min_sharpness: Option<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
enum ThresholdKind {
    Otsu,
    MeanStd,
    Percentile,
}

impl TryFrom<ThresholdTable> for ThresholdConfig {
    type Error = String;

    fn try_from(t: ThresholdTable) -> Result<Self, String> {
        let kind = t.kind.unwrap_or(ThresholdKind::Otsu);
        let unused = |name: &str| format!("`{name}` does not apply to kind = {kind:?}");
        let rule = match (kind, t.k, t.p) {
            (ThresholdKind::Otsu, None, None) => ThresholdRule::Otsu,
            (ThresholdKind::MeanStd, Some(k), None) => ThresholdRule::MeanStd { k },
            (ThresholdKind::Percentile, None, Some(p)) => ThresholdRule::Percentile { p },
            (ThresholdKind::MeanStd, None, _) => return Err("missing field `k`".into()),
            (ThresholdKind::Percentile, _, None) => return Err("missing field `p`".into()),
            (_, Some(_), _) => return Err(unused("k")),
            (_, _, Some(_)) => return Err(unused("p")),
        };
        Ok(Self {
            rule,
            min_sharpness: t.min_sharpness.unwrap_or(Self::default().min_sharpness),
        })
    }
}

impl From<ThresholdConfig> for ThresholdTable {
    fn from(c: ThresholdConfig) -> Self {
        let (kind, k, p) = match c.rule {
            ThresholdRule::Otsu => (ThresholdKind::Otsu, None, None),
            ThresholdRule::MeanStd { k } => (ThresholdKind::MeanStd, Some(k), None),
            ThresholdRule::Percentile { p } => (ThresholdKind::Percentile, None, Some(p)),
        };
        Self {
            kind: Some(kind),
            k,
            p,
            min_sharpness: Some(c.min_sharpness),
        }
    }
}

/// The slicer part (`[perception.slicer]`): how the event stream is cut
/// into windows and what happens to events that break the stream's rules.
/// Read by [`WindowSlicer`](crate::WindowSlicer).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct SlicerConfig {
    /// Integration time ΔT of one event frame, µs. Default 1000 (the paper's 1 ms).
    pub window_us: i64,
    /// Longest run of consecutive empty windows the stream answers with a
    /// command each; after that a quiet gap (a paused sensor, a timestamp
    /// jump) is skipped up to the next event's window and the skipped
    /// windows are counted. Default 1000 (1 s at ΔT = 1 ms).
    pub max_quiet_windows: u64,
    /// Drop (and count) out-of-order or off-sensor events instead of
    /// returning an error. Default false (error).
    pub drop_invalid_events: bool,
}

impl Default for SlicerConfig {
    fn default() -> Self {
        Self {
            window_us: 1000,
            max_quiet_windows: 1000,
            drop_invalid_events: false,
        }
    }
}

/// Longest accepted window or window period, µs (1 hour): keeps window
/// arithmetic far from overflow.
pub(crate) const MAX_WINDOW_US: i64 = 3_600_000_000;

impl SlicerConfig {
    /// Field-relative validation (`window_us`).
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] for a window outside 1 µs ..= 1 h.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_window_us("window_us", self.window_us)
    }
}

pub(crate) fn check_window_us(field: &str, value: i64) -> Result<(), ConfigError> {
    if (1..=MAX_WINDOW_US).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("must be in 1..={MAX_WINDOW_US} µs (1 h), got {value}"),
        ))
    }
}

/// The policy part (`[perception.policy]`): the free-space policy shared
/// by every method of the benchmark, from obstacle mask to velocity
/// command (see [`command_from_obstacle_mask`](crate::command_from_obstacle_mask)).
///
/// Distances "at Z_f" are converted to image angles at the sensor's focus
/// distance: that is where the method sees obstacles sharply.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, DocumentedFields)]
#[serde(default, deny_unknown_fields)]
pub struct PolicyConfig {
    /// Extra clearance each side of the robot, m. Default 0.15: the most
    /// that keeps the robot's width plus margins (0.8 m) within
    /// `fill_gap_m`, and on the development trial set the close passes
    /// (a trunk dodged, then clipped beside the robot) were most of
    /// defocus's failures (README, "Current results").
    pub clearance_margin_m: f64,
    /// Constant forward speed, m/s. Default 1.5.
    pub forward_speed_mps: f64,
    /// Largest lateral speed command, m/s. Default 1.0.
    pub max_lateral_speed_mps: f64,
    /// Lateral gain (dimensionless): `v_y = gain · v_x · tan(target yaw)`, so
    /// 1.0 points the velocity at the target. Default 1.0.
    pub lateral_gain: f64,
    /// Vertical gain: `v_z = gain · v_x · tan(target pitch)`. Default 0.0
    /// (altitude held by the flight controller).
    pub vertical_gain: f64,
    /// Largest vertical speed command, m/s. Default 0.5.
    pub max_vertical_speed_mps: f64,
    /// Goal blending weight in [0, 1] when the goal bearing is not itself
    /// clear: target = w·(clear bearing nearest the goal) + (1 − w)·(centre of
    /// the chosen free region). Default 0.5.
    pub goal_weight: f64,
    /// Fraction of the considered rows of a mask column that must be
    /// obstacle for the column to count as blocked, in (0, 1]. Default 0.25.
    pub column_occupancy_min: f64,
    /// Rows of the mask that count, as fractions of the image height from
    /// the top, `[top, bottom]`. Default `[0.0, 1.0]` (all rows).
    pub rows_considered_frac: [f64; 2],
    /// Free gaps between blocked columns narrower than this width at Z_f are
    /// filled, m. Default 0.8: flying at a trunk, the focus of expansion
    /// leaves an event-free hole inside its outline; filling it stops the
    /// policy from aiming at the hole (a 0.4 m trunk's hole is filled down to
    /// 0.75 m away). Real gaps narrower than this are given up: choose it
    /// at or above the robot's width plus margins (0.8 m by default).
    pub fill_gap_m: f64,
    /// Blocked column runs narrower than this width at Z_f are dropped as
    /// speckle, m. Default 0.05.
    pub min_obstacle_width_m: f64,
    /// Whether the image border counts as free (the unseen world beyond
    /// may continue a free region) rather than as an obstacle. Default true.
    pub border_is_free: bool,
    /// Extra cost for switching to a free region that does not contain the
    /// previous target, rad. Stops flip-flopping around a trunk dead ahead.
    /// Default 0.1.
    pub switch_penalty_rad: f64,
    /// Weight of the previous windows in the column occupancy, in [0, 1):
    /// `occ = s·occ_prev + (1 − s)·occ_now`. A 1 ms window holds only the
    /// pixels whose threshold crossing happened to fall in it, so one
    /// window's columns flicker; smoothing steadies the choice of free
    /// region, but it also lags an obstacle's onset: at s = 0.75 a trunk
    /// that appears at occupancy 0.5 blocks only in its third window
    /// (0.125, 0.22, 0.29 against `column_occupancy_min` 0.25), and at the
    /// closed loop's 20 Hz those 0.15 s are a sixth of the distance a
    /// dodge has. `occupancy_hold` keeps the memory without the lag.
    /// Default 0.0 (no moving average).
    pub occupancy_smoothing: f64,
    /// Peak hold of column occupancy across windows, in [0, 1): `occ =
    /// max(occ_now, h·occ_prev)`. Unlike the moving average above, an
    /// obstacle that appears is blocked at once (no onset lag), while one
    /// that flickers out of a 1 ms window is remembered for a few windows
    /// (h = 0.6: a column at occupancy 0.6 stays blocked ~2 windows after it
    /// last fired). Default 0.6.
    pub occupancy_hold: f64,
    /// Dodge commitment: once the policy dodges an obstacle on the goal
    /// bearing to one side, a free region on the other side of the goal
    /// bearing costs this much more, rad, until the goal bearing has been
    /// clear for `commit_release_windows` windows. Stops the side from
    /// flipping window to window in front of a trunk. 0 disables the
    /// commitment altogether (and with it the hold-back below).
    /// Default 0.35.
    pub commit_margin_rad: f64,
    /// Consecutive windows with the goal bearing clear after which the
    /// dodge commitment is released (≥ 1). Until then the target may not
    /// cross the optical axis back towards the obstacle's side: the
    /// obstacle just dodged is beside the robot, out of view, and turning
    /// straight back to the goal would clip it. Default 10 (0.5 s at the
    /// closed loop's 20 Hz, ≈ 0.75 m at 1.5 m/s: past a trunk's radius
    /// plus the robot's; a few windows are not).
    pub commit_release_windows: u32,
    /// Distance at which the robot's clearance `robot.radius_m +
    /// clearance_margin_m` is turned into an angle, m: obstacles are
    /// inflated by `atan(clearance / d)` each side. `None` = Z_f. Nearer than
    /// Z_f inflates more: the policy must still hold its line when the
    /// obstacle is ~1 m ahead, and a constant angular margin shrinks in
    /// metres as the obstacle nears (0.3 m of clearance seen at Z_f = 1.5 m
    /// is 0.2 m at 1 m). Default `Some(1.0)` (0.38 rad each side with the
    /// default radius and margin).
    pub clearance_distance_m: Option<f64>,
    /// Forward speed while dodging (the goal bearing is blocked), m/s;
    /// the lateral command keeps using `forward_speed_mps`, so the robot
    /// steers more steeply round the obstacle. `None` = `forward_speed_mps`.
    /// Default `None`.
    pub dodge_forward_speed_mps: Option<f64>,
    /// Forward speed when no free region is wide enough (the brake), m/s.
    /// Default 0.0 (stop).
    pub blocked_forward_speed_mps: f64,
    /// Lateral speed when blocked, towards the side with more free columns,
    /// m/s. Default 0.0 (stop).
    pub blocked_lateral_speed_mps: f64,
    /// Depth band a sharp obstacle lies in, as fractions of Z_f, `[near,
    /// far]`: the obstacle memory keeps each blocked run as the wedge
    /// between its edge bearings over these depths (no depth is measured;
    /// sharp at this aperture means near Z_f). Default `[0.7, 1.75]`: where
    /// the default lens (f/1.6, Z_f = 1.5 m) blurs a point by at most 4 px
    /// (3.98 px at both ends), the blur up to which trunks show as blocked
    /// runs in the closed loop.
    pub memory_depth_frac: [f64; 2],
    /// Windows an obstacle stays remembered after it was last seen (it is
    /// forgotten sooner once the robot has passed it). 0 turns the memory
    /// off. Default 0 (off): on the development trial set the memory lost
    /// more flights than it saved, because a wedge spans the whole band's
    /// depths, not the obstacle's, and so forbids free bearings beside and
    /// behind a trunk already passed (README, "Current results"). 40 keeps
    /// an obstacle 2 s at 20 Hz, longer than it takes to fly past the
    /// band's far end at 1.5 m/s.
    pub memory_windows: u32,
}

impl Default for PolicyConfig {
    fn default() -> Self {
        Self {
            clearance_margin_m: 0.15,
            forward_speed_mps: 1.5,
            max_lateral_speed_mps: 1.0,
            lateral_gain: 1.0,
            vertical_gain: 0.0,
            max_vertical_speed_mps: 0.5,
            goal_weight: 0.5,
            column_occupancy_min: 0.25,
            rows_considered_frac: [0.0, 1.0],
            fill_gap_m: 0.8,
            min_obstacle_width_m: 0.05,
            border_is_free: true,
            switch_penalty_rad: 0.1,
            occupancy_smoothing: 0.0,
            occupancy_hold: 0.6,
            commit_margin_rad: 0.35,
            commit_release_windows: 10,
            clearance_distance_m: Some(1.0),
            dodge_forward_speed_mps: None,
            blocked_forward_speed_mps: 0.0,
            blocked_lateral_speed_mps: 0.0,
            memory_depth_frac: [0.7, 1.75],
            memory_windows: 0,
        }
    }
}

impl PolicyConfig {
    /// Check every field; the error names the field relative to the part
    /// (`goal_weight`); wrap with [`ConfigError::within`].
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the first field that fails.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_non_negative("clearance_margin_m", self.clearance_margin_m)?;
        check_non_negative("forward_speed_mps", self.forward_speed_mps)?;
        check_non_negative("max_lateral_speed_mps", self.max_lateral_speed_mps)?;
        check_non_negative("lateral_gain", self.lateral_gain)?;
        check_non_negative("vertical_gain", self.vertical_gain)?;
        check_non_negative("max_vertical_speed_mps", self.max_vertical_speed_mps)?;
        check_unit_interval("goal_weight", self.goal_weight)?;
        check_unit_interval("column_occupancy_min", self.column_occupancy_min)?;
        if self.column_occupancy_min == 0.0 {
            return Err(ConfigError::new(
                "column_occupancy_min",
                "must be > 0 (0 would block every column), got 0",
            ));
        }
        let [top, bottom] = self.rows_considered_frac;
        if !(top.is_finite() && bottom.is_finite() && 0.0 <= top && top < bottom && bottom <= 1.0) {
            return Err(ConfigError::new(
                "rows_considered_frac",
                format!("must satisfy 0 <= top < bottom <= 1, got [{top}, {bottom}]"),
            ));
        }
        check_non_negative("fill_gap_m", self.fill_gap_m)?;
        check_non_negative("min_obstacle_width_m", self.min_obstacle_width_m)?;
        check_non_negative("switch_penalty_rad", self.switch_penalty_rad)?;
        check_memory_weight("occupancy_smoothing", self.occupancy_smoothing)?;
        check_memory_weight("occupancy_hold", self.occupancy_hold)?;
        check_non_negative("commit_margin_rad", self.commit_margin_rad)?;
        if self.commit_release_windows == 0 {
            return Err(ConfigError::new(
                "commit_release_windows",
                "must be at least 1, got 0",
            ));
        }
        if let Some(d) = self.clearance_distance_m {
            check_positive("clearance_distance_m", d)?;
        }
        if let Some(v) = self.dodge_forward_speed_mps {
            check_non_negative("dodge_forward_speed_mps", v)?;
        }
        check_non_negative("blocked_forward_speed_mps", self.blocked_forward_speed_mps)?;
        check_non_negative("blocked_lateral_speed_mps", self.blocked_lateral_speed_mps)?;
        let [near, far] = self.memory_depth_frac;
        if !(near.is_finite() && far.is_finite() && 0.0 < near && near <= far) {
            return Err(ConfigError::new(
                "memory_depth_frac",
                format!("must satisfy 0 < near <= far, got [{near}, {far}]"),
            ));
        }
        Ok(())
    }
}

/// The `[perception]` section: the perception step's configuration in its
/// named parts. The sensor geometry, the remaining input, comes from the
/// camera ([`SensorGeometry`](blurnav_core::SensorGeometry), `[camera]` in
/// a blurnav file) and is passed beside it.
///
/// Files written before the parts existed, with every key flat under
/// `[perception]` (`window_us`, `min_sharpness`, `robot_radius_m`,
/// `forward_speed_mps`, …), still load: each old key goes to its part.
/// A file may not give the same value both ways.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "legacy::PerceptionTable")]
pub struct PerceptionConfig {
    /// `[perception.slicer]`: window length, quiet gaps, bad events.
    pub slicer: SlicerConfig,
    /// `[perception.measure]`: the focus measure. Default 32×32 local
    /// variance sampled every 8 px.
    pub measure: FocusMeasure,
    /// `[perception.threshold]`: adaptive rule and absolute floor.
    pub threshold: ThresholdConfig,
    /// `[perception.policy]`: obstacle mask → velocity command.
    pub policy: PolicyConfig,
    /// `[perception.robot]`: the robot's size, which the collision checks
    /// of the closed loop read too.
    pub robot: RobotConfig,
}

impl PerceptionConfig {
    /// Check every part; the error names the field relative to the
    /// section (`measure.window_px`, `policy.goal_weight`); wrap with
    /// [`ConfigError::within`]`("perception")`.
    ///
    /// # Errors
    ///
    /// A [`ConfigError`] naming the first field that fails.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.slicer.validate().map_err(|e| e.within("slicer"))?;
        self.measure.validate().map_err(|e| e.within("measure"))?;
        self.threshold
            .validate()
            .map_err(|e| e.within("threshold"))?;
        self.policy.validate().map_err(|e| e.within("policy"))?;
        self.robot.validate().map_err(|e| e.within("robot"))?;
        Ok(())
    }
}

/// Documentation of the enums' keys (the tag and the variants' fields),
/// which the field derive cannot reach: `(part, key, text)`, in the words
/// of the variants' doc comments.
const ENUM_KEY_DOCS: [(&str, &str, &str); 7] = [
    (
        "measure",
        "kind",
        "Focus measure: local_variance (the paper's, default), tiled_variance,\n\
         event_rate, laplacian_energy or tenengrad; see blurnav_focus::FocusMeasure.",
    ),
    ("measure", "window_px", "Window side, pixels (paper: 32)."),
    (
        "measure",
        "stride_px",
        "Distance between samples, pixels (1 = every pixel; <= window_px).",
    ),
    ("measure", "tile_px", "Tile side, pixels (tiled_variance)."),
    (
        "threshold",
        "kind",
        "Adaptive threshold rule: otsu (default), mean_std (mean + k·σ) or\n\
         percentile (the p-th percentile of the map, nearest rank).",
    ),
    (
        "threshold",
        "k",
        "Number of standard deviations above the mean (mean_std), dimensionless.",
    ),
    ("threshold", "p", "Percentile in [0, 100] (percentile)."),
];

impl PerceptionConfig {
    /// The documentation of `key` in the part `[perception.<part>]` (as a
    /// file writes it), taken from the field's doc comment: what a printed
    /// configuration shows above each key. `None` for a key that is not
    /// there.
    pub fn key_doc(part: &str, key: &str) -> Option<&'static str> {
        let field = match (part, key) {
            ("slicer", _) => SlicerConfig::get_field_docs(key).ok(),
            ("policy", _) => PolicyConfig::get_field_docs(key).ok(),
            ("robot", _) => RobotConfig::get_field_docs(key).ok(),
            ("threshold", "min_sharpness") => ThresholdConfig::get_field_docs(key).ok(),
            _ => None,
        };
        field.or_else(|| {
            ENUM_KEY_DOCS
                .iter()
                .find(|(p, k, _)| *p == part && *k == key)
                .map(|(_, _, text)| *text)
        })
    }
}

/// `value` must lie in `range`, which the message spells `spelt`.
fn check_in(
    field: &str,
    value: f64,
    range: impl std::ops::RangeBounds<f64>,
    spelt: &str,
) -> Result<(), ConfigError> {
    if value.is_finite() && range.contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::new(
            field,
            format!("must be in {spelt}, got {value}"),
        ))
    }
}

fn check_unit_interval(field: &str, value: f64) -> Result<(), ConfigError> {
    check_in(field, value, 0.0..=1.0, "[0, 1]")
}

/// A weight of the previous windows: in [0, 1) (1 would never forget).
fn check_memory_weight(field: &str, value: f64) -> Result<(), ConfigError> {
    check_in(field, value, 0.0..1.0, "[0, 1)")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip_through_toml() {
        let c = PerceptionConfig::default();
        c.validate().unwrap();
        let text = toml::to_string(&c).unwrap();
        for part in [
            "[slicer]",
            "[measure]",
            "[threshold]",
            "[policy]",
            "[robot]",
        ] {
            assert!(text.contains(part), "{part} missing from\n{text}");
        }
        let back: PerceptionConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
        let c: PerceptionConfig = toml::from_str(
            "[slicer]\nwindow_us = 500\n[measure]\nkind = \"tenengrad\"\nwindow_px = 16\nstride_px = 4\n[threshold]\nkind = \"mean_std\"\nk = 2.5\n",
        )
        .unwrap();
        assert_eq!(c.slicer.window_us, 500);
        assert_eq!(c.measure.window_and_stride_px(), (16, 4));
        assert_eq!(c.threshold.rule, ThresholdRule::MeanStd { k: 2.5 });
        assert_eq!(c.threshold.min_sharpness, 0.01);
        // Every rule survives the flat threshold table.
        for rule in [
            ThresholdRule::Otsu,
            ThresholdRule::MeanStd { k: -0.5 },
            ThresholdRule::Percentile { p: 90.0 },
        ] {
            let c = PerceptionConfig {
                threshold: ThresholdConfig {
                    rule,
                    min_sharpness: 0.2,
                },
                ..Default::default()
            };
            let back: PerceptionConfig = toml::from_str(&toml::to_string(&c).unwrap()).unwrap();
            assert_eq!(back, c);
        }
    }

    #[test]
    fn old_flat_files_load_into_the_parts() {
        // The `[perception]` section `blurnav config --print-defaults` wrote
        // before the parts existed: today's defaults, but for the
        // clearance margin, whose default has changed since and which the
        // file spells out.
        let old = include_str!("../../tests/data/perception_flat_defaults.toml");
        let table: toml::Table = toml::from_str(old).unwrap();
        let section = table["perception"].clone();
        let c: PerceptionConfig = section.try_into().unwrap();
        let mut expected = PerceptionConfig::default();
        expected.policy.clearance_margin_m = 0.05;
        assert_eq!(c, expected);

        // Each old key lands in its part.
        let c: PerceptionConfig = toml::from_str(
            "window_us = 500\nmax_quiet_windows = 7\ndrop_invalid_events = true\n\
             min_sharpness = 0.5\nrobot_radius_m = 0.4\nforward_speed_mps = 2.0\n\
             clearance_distance_m = 2.5\ndodge_forward_speed_mps = 0.7\n\
             rows_considered_frac = [0.1, 0.9]\ncommit_release_windows = 3\n\
             threshold = { kind = \"percentile\", p = 80.0 }\n\
             measure = { kind = \"tiled_variance\", tile_px = 16 }",
        )
        .unwrap();
        assert_eq!(
            c.slicer,
            SlicerConfig {
                window_us: 500,
                max_quiet_windows: 7,
                drop_invalid_events: true
            }
        );
        assert_eq!(
            c.threshold,
            ThresholdConfig {
                rule: ThresholdRule::Percentile { p: 80.0 },
                min_sharpness: 0.5
            }
        );
        assert_eq!(c.robot.radius_m, 0.4);
        assert_eq!(c.policy.forward_speed_mps, 2.0);
        assert_eq!(c.policy.clearance_distance_m, Some(2.5));
        assert_eq!(c.policy.dodge_forward_speed_mps, Some(0.7));
        assert_eq!(c.policy.rows_considered_frac, [0.1, 0.9]);
        assert_eq!(c.policy.commit_release_windows, 3);
        assert_eq!(c.measure, FocusMeasure::TiledVariance { tile_px: 16 });
    }

    #[test]
    fn one_value_given_both_ways_is_an_error() {
        for (text, key) in [
            (
                "robot_radius_m = 0.3\n[robot]\nradius_m = 0.3",
                "robot_radius_m",
            ),
            ("window_us = 500\n[slicer]\nwindow_us = 500", "window_us"),
            (
                "lateral_gain = 2.0\n[policy]\ngoal_weight = 0.3",
                "lateral_gain",
            ),
            (
                "min_sharpness = 0.1\n[threshold]\nmin_sharpness = 0.1",
                "min_sharpness",
            ),
        ] {
            let e = toml::from_str::<PerceptionConfig>(text).unwrap_err();
            assert!(e.to_string().contains(key), "{text}: {e}");
        }
        // The old flat floor beside a threshold rule is the old layout itself.
        let c: PerceptionConfig =
            toml::from_str("min_sharpness = 0.1\nthreshold = { kind = \"otsu\" }").unwrap();
        assert_eq!(c.threshold.min_sharpness, 0.1);
    }

    #[test]
    fn bad_values_name_the_field() {
        let mut c = PerceptionConfig::default();
        c.slicer.window_us = 0;
        assert_eq!(c.validate().unwrap_err().field, "slicer.window_us");
        let c = PerceptionConfig {
            measure: FocusMeasure::LocalVariance {
                window_px: 8,
                stride_px: 16,
            },
            ..Default::default()
        };
        let e = c.validate().unwrap_err().within("perception");
        assert_eq!(e.field, "perception.measure.stride_px");
        assert!(e.reason.contains("16"), "{e}");
        let mut c = PerceptionConfig::default();
        c.threshold.rule = ThresholdRule::Percentile { p: 101.0 };
        assert_eq!(c.validate().unwrap_err().field, "threshold.p");
        let mut c = PerceptionConfig::default();
        c.policy.goal_weight = f64::NAN;
        assert_eq!(c.validate().unwrap_err().field, "policy.goal_weight");
        let mut c = PerceptionConfig::default();
        c.robot.radius_m = -1.0;
        assert_eq!(c.validate().unwrap_err().field, "robot.radius_m");
        let mut c = PerceptionConfig::default();
        c.policy.rows_considered_frac = [0.5, 0.5];
        assert_eq!(
            c.validate().unwrap_err().field,
            "policy.rows_considered_frac"
        );
        let mut c = PerceptionConfig::default();
        c.threshold.min_sharpness = -0.1;
        assert_eq!(c.validate().unwrap_err().field, "threshold.min_sharpness");
    }

    #[test]
    fn every_key_a_file_may_hold_is_documented() {
        let mut configs = vec![PerceptionConfig::default()];
        for (rule, measure) in [
            (
                ThresholdRule::MeanStd { k: 1.0 },
                FocusMeasure::TiledVariance { tile_px: 8 },
            ),
            (
                ThresholdRule::Percentile { p: 50.0 },
                FocusMeasure::default(),
            ),
        ] {
            let mut c = PerceptionConfig {
                measure,
                ..Default::default()
            };
            c.threshold.rule = rule;
            c.policy.dodge_forward_speed_mps = Some(1.0);
            configs.push(c);
        }
        for c in configs {
            let text = toml::to_string(&c).unwrap();
            let table: toml::Table = toml::from_str(&text).unwrap();
            for (part, keys) in &table {
                for key in keys.as_table().unwrap().keys() {
                    let doc = PerceptionConfig::key_doc(part, key);
                    assert!(doc.is_some_and(|d| d.len() > 10), "[{part}] {key}");
                }
            }
        }
        assert_eq!(PerceptionConfig::key_doc("policy", "no_such_key"), None);
        assert_eq!(PerceptionConfig::key_doc("flight", "altitude_m"), None);
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let e = toml::from_str::<PerceptionConfig>("window_ms = 1").unwrap_err();
        assert!(e.to_string().contains("window_ms"), "{e}");
        let e = toml::from_str::<PerceptionConfig>(
            "measure = { kind = \"local_variance\", window_px = 32, stride_px = 8, sride = 1 }",
        )
        .unwrap_err();
        assert!(e.to_string().contains("sride"), "{e}");
        let e = toml::from_str::<PerceptionConfig>("threshold = { kind = \"otsux\" }").unwrap_err();
        assert!(e.to_string().contains("otsux"), "{e}");
        let e = toml::from_str::<PerceptionConfig>("[policy]\nlateral_gian = 1.0").unwrap_err();
        assert!(e.to_string().contains("lateral_gian"), "{e}");
        let e = toml::from_str::<PerceptionConfig>("[threshold]\nkind = \"otsu\"\nk = 1.0")
            .unwrap_err();
        assert!(e.to_string().contains("`k`"), "{e}");
        let e = toml::from_str::<PerceptionConfig>("[threshold]\nkind = \"mean_std\"").unwrap_err();
        assert!(e.to_string().contains("missing field `k`"), "{e}");
    }
}
