//! The one configuration file: every section of blurnav in one struct.

use std::path::Path;

use blurnav_baselines::{FlowConfig, GtDepthConfig, OnnxDepthConfig};
use blurnav_core::{ConfigError, ThinLens, check_finite, check_positive};
use blurnav_esim::{EsimConfig, INDOOR_LUX, SensorPreset};
use blurnav_focus::PerceptionConfig;
use blurnav_nav::FlightConfig;
use blurnav_render::RenderConfig;
use blurnav_scene::ForestParams;
use serde::{Deserialize, Serialize};

use crate::error::EvalError;

/// The `[trial]` section: one closed-loop flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrialConfig {
    /// Master seed: the forest, the emulator's thresholds and random
    /// phases all derive from it. Default 1.
    pub seed: u64,
    /// Start position, world x and y in metres (flown at
    /// `flight.altitude_m`). Default [1.5, 5.0]: 1.5 m in from the room's
    /// near wall, mid-width of the default 24 × 10 m room.
    pub start_xy_m: [f64; 2],
    /// Goal position, world x and y in metres. Default [22.5, 5.0].
    pub goal_xy_m: [f64; 2],
    /// Initial heading, radians; `None` (the default) faces the goal.
    pub start_yaw_rad: Option<f64>,
    /// The goal is reached when the robot centre is within this horizontal
    /// distance of it, metres. Default 0.5.
    pub goal_radius_m: f64,
    /// Trunk-free disc kept around the start and the goal when the forest
    /// is generated, metres (added to `scene.keep_out`). Default 1.0.
    pub keep_out_radius_m: f64,
    /// Give up (a failure, not a collision) after this much simulated
    /// time, seconds. Default 40.
    pub time_limit_s: f64,
    /// Perception and command rate, Hz: one 1 ms event window is looked at
    /// every 1/rate seconds and its command is held until the next.
    /// Default 20 (7.5 cm of flight per command at 1.5 m/s).
    pub control_rate_hz: f64,
    /// Frames rendered per event window (its start, its end and evenly
    /// spaced ones between), ≥ 2; the emulator interpolates log intensity
    /// linearly between them. Default 2: over 1 ms the image moves under
    /// ~1 px even beside a trunk at 0.5 m, where linear interpolation is
    /// accurate, and rendering is the closed loop's dominant cost.
    pub sensor_subsamples: u32,
    /// How the emulator's per-pixel reference levels start each window.
    /// Default `carry`: one emulator follows the whole flight; between
    /// windows it takes one coarse step to the window's first frame
    /// (events of that step discarded), so each pixel keeps the hysteresis
    /// state it would have on a real sensor. `random-phase` resets every
    /// window to a random steady-state phase (docs/design.md §4's fast mode); on
    /// rendered forest frames it over-counts against continuous emulation
    /// (blurnav-esim's `tests/rendered.rs` measures by how much), so it is
    /// not the default.
    pub window_start: WindowStart,
    /// Sensor-to-command latency, µs: a window's command starts to act
    /// this long after the window closes (until then the previous command
    /// holds). Default 1200 = one USB transport delay of 1 ms (libcaer's
    /// default early-packet delay for the DVXplorer and DAVIS: the camera
    /// ships a packet of events at latest 8 × 125 µs after its first
    /// event, so an event waits up to 1 ms before it leaves the camera)
    /// plus the perception step's time, rounded up (its measured median is
    /// in the perception benchmark's output and the README). 0 acts on the
    /// command at once,
    /// as if perception were instantaneous and the window had no length.
    pub latency_us: i64,
}

/// See [`TrialConfig::window_start`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WindowStart {
    /// Carry the emulator state across windows (one coarse step between).
    #[default]
    Carry,
    /// Reset every window to a random steady-state reference phase.
    RandomPhase,
}

impl Default for TrialConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            start_xy_m: [1.5, 5.0],
            goal_xy_m: [22.5, 5.0],
            start_yaw_rad: None,
            goal_radius_m: 0.5,
            keep_out_radius_m: 1.0,
            time_limit_s: 40.0,
            control_rate_hz: 20.0,
            sensor_subsamples: 2,
            window_start: WindowStart::Carry,
            latency_us: DEFAULT_LATENCY_US,
        }
    }
}

/// Longest accepted latency, µs.
const MAX_LATENCY_US: i64 = 1_000_000;

/// [`TrialConfig::latency_us`]'s default, µs: one USB transport delay plus
/// the perception step's time, rounded up (see [`TrialConfig::latency_us`]).
pub const DEFAULT_LATENCY_US: i64 = 1200;

impl TrialConfig {
    /// Check every field; names are relative, wrap with `within("trial")`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (i, v) in self.start_xy_m.iter().enumerate() {
            check_finite(&format!("start_xy_m[{i}]"), *v)?;
        }
        for (i, v) in self.goal_xy_m.iter().enumerate() {
            check_finite(&format!("goal_xy_m[{i}]"), *v)?;
        }
        if let Some(y) = self.start_yaw_rad {
            check_finite("start_yaw_rad", y)?;
        }
        check_positive("goal_radius_m", self.goal_radius_m)?;
        if !(self.keep_out_radius_m.is_finite() && self.keep_out_radius_m >= 0.0) {
            return Err(ConfigError::new(
                "keep_out_radius_m",
                format!(
                    "must be a finite number ≥ 0, got {}",
                    self.keep_out_radius_m
                ),
            ));
        }
        check_positive("time_limit_s", self.time_limit_s)?;
        check_positive("control_rate_hz", self.control_rate_hz)?;
        if self.control_rate_hz > 1000.0 {
            return Err(ConfigError::new(
                "control_rate_hz",
                format!(
                    "must be at most 1000 Hz (one window per millisecond), got {}",
                    self.control_rate_hz
                ),
            ));
        }
        if !(0..=MAX_LATENCY_US).contains(&self.latency_us) {
            return Err(ConfigError::new(
                "latency_us",
                format!(
                    "must be in 0..={MAX_LATENCY_US} µs (one second), got {}",
                    self.latency_us
                ),
            ));
        }
        if self.sensor_subsamples < 2 {
            return Err(ConfigError::new(
                "sensor_subsamples",
                format!(
                    "must be at least 2 (the window's start and end), got {}",
                    self.sensor_subsamples
                ),
            ));
        }
        Ok(())
    }

    /// Time from a window's start until its command acts, µs: the window
    /// itself, then [`latency_us`](Self::latency_us).
    pub fn command_delay_us(&self, window_us: i64) -> i64 {
        window_us + self.latency_us
    }

    /// Control period in whole microseconds.
    pub fn control_period_us(&self) -> i64 {
        (1e6 / self.control_rate_hz).round() as i64
    }
}

/// Everything blurnav reads from a configuration file, one section per
/// stage. Missing sections and fields take their defaults; unknown ones
/// are an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlurnavConfig {
    /// `[camera]`: thin-lens optics and resolution.
    pub camera: ThinLens,
    /// `[scene]`: the forest generator.
    pub scene: ForestParams,
    /// `[render]`: the renderer.
    pub render: RenderConfig,
    /// `[esim]`: the event-camera emulator. Default: the
    /// [`DEFAULT_SENSOR`] preset (a DVXplorer) at [`INDOOR_LUX`]. In a
    /// file, `preset = "ideal" | "v2e-clean" | "v2e-noisy" | "dvxplorer" |
    /// "davis346"` and `scene_lux = …` choose the model the other keys of
    /// the section override; keys left out take that preset's values
    /// (without `preset`, the default sensor's).
    #[serde(deserialize_with = "esim_over_preset")]
    pub esim: EsimConfig,
    /// `[perception]`: event frame → sharpness → free space → command.
    pub perception: PerceptionConfig,
    /// `[flight]`: the quadrotor and its controller.
    pub flight: FlightConfig,
    /// `[trial]`: start, goal, limits, rates.
    pub trial: TrialConfig,
    /// `[gt_depth]`: the `gt-depth` baseline, the renderer's depth
    /// thresholded at the defocus method's near band.
    pub gt_depth: GtDepthConfig,
    /// `[flow]`: the `flow` baseline, dense optical flow (resolution,
    /// Horn–Schunck solver, smallest usable parallax, near band).
    pub flow: FlowConfig,
    /// `[onnx_depth]`: the `onnx-depth` method's model file and its input
    /// and output conventions (defaults fit MiDaS v2.1 small). Read only
    /// by that method, which needs the `onnx` cargo feature; with
    /// `model_path` empty (the default) the method is reported as
    /// "not run: no model".
    pub onnx_depth: OnnxDepthConfig,
}

/// The sensor the benchmark flies unless told otherwise: a DVXplorer, the
/// paper's camera family, with its measured noise (docs/design.md §4).
pub const DEFAULT_SENSOR: SensorPreset = SensorPreset::Dvxplorer;

impl Default for BlurnavConfig {
    fn default() -> Self {
        Self {
            camera: ThinLens::default(),
            scene: ForestParams::default(),
            render: RenderConfig::default(),
            esim: DEFAULT_SENSOR.config(INDOOR_LUX),
            perception: PerceptionConfig::default(),
            flight: FlightConfig::default(),
            trial: TrialConfig::default(),
            gt_depth: GtDepthConfig::default(),
            flow: FlowConfig::default(),
            onnx_depth: OnnxDepthConfig::default(),
        }
    }
}

/// `[esim]` as written: the keys given laid over the preset the section
/// names (`preset`, default [`DEFAULT_SENSOR`]) at its `scene_lux`
/// (default [`INDOOR_LUX`]), nested tables key by key; unknown keys are
/// still an error.
fn esim_over_preset<'de, D: serde::Deserializer<'de>>(d: D) -> Result<EsimConfig, D::Error> {
    use serde::de::Error;
    let mut given = toml::Table::deserialize(d)?;
    let preset = match given.remove("preset") {
        None => DEFAULT_SENSOR,
        Some(toml::Value::String(name)) => name.parse().map_err(D::Error::custom)?,
        Some(other) => {
            return Err(D::Error::custom(format!(
                "preset: expected a preset name, got {other}"
            )));
        }
    };
    let lux = match given.remove("scene_lux") {
        None => INDOOR_LUX,
        Some(v) => v
            .as_float()
            .or_else(|| v.as_integer().map(|i| i as f64))
            .filter(|l| l.is_finite() && *l >= 0.0)
            .ok_or_else(|| D::Error::custom(format!("scene_lux: expected lux ≥ 0, got {v}")))?,
    };
    let mut merged = toml::Table::try_from(preset.config(lux)).map_err(D::Error::custom)?;
    overlay(&mut merged, given);
    EsimConfig::deserialize(toml::Value::Table(merged)).map_err(D::Error::custom)
}

/// `top`'s keys written over `base`'s, recursing into tables both hold.
fn overlay(base: &mut toml::Table, top: toml::Table) {
    for (key, value) in top {
        match (base.get_mut(&key), value) {
            (Some(toml::Value::Table(b)), toml::Value::Table(t)) => overlay(b, t),
            (_, value) => {
                base.insert(key, value);
            }
        }
    }
}

impl BlurnavConfig {
    /// Validate every section; the error's field is the full dotted path
    /// (`camera.f_number`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.camera.validate().map_err(|e| e.within("camera"))?;
        self.scene.validate().map_err(|e| e.within("scene"))?;
        self.render.validate().map_err(|e| e.within("render"))?;
        self.esim.validate().map_err(|e| e.within("esim"))?;
        self.perception
            .validate()
            .map_err(|e| e.within("perception"))?;
        self.flight.validate().map_err(|e| e.within("flight"))?;
        self.trial.validate().map_err(|e| e.within("trial"))?;
        self.gt_depth.validate().map_err(|e| e.within("gt_depth"))?;
        self.flow.validate().map_err(|e| e.within("flow"))?;
        // An empty model path is the documented "no model" state, not an
        // error; everything else is checked whenever a model is named.
        if !self.onnx_depth.model_path.as_os_str().is_empty() {
            self.onnx_depth
                .validate()
                .map_err(|e| e.within("onnx_depth"))?;
        }
        Ok(())
    }

    /// Parse and validate TOML text. `origin` names the source in errors
    /// (a file path, or e.g. `<string>`).
    pub fn from_toml_str_named(text: &str, origin: &str) -> Result<Self, EvalError> {
        let config: Self = toml::from_str(text).map_err(|e| EvalError::ConfigParse {
            path: origin.to_owned(),
            message: e.to_string(),
        })?;
        config.validate().map_err(|e| EvalError::ConfigInvalid {
            path: origin.to_owned(),
            source: e,
        })?;
        Ok(config)
    }

    /// Parse and validate TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, EvalError> {
        Self::from_toml_str_named(text, "<string>")
    }

    /// Read, parse and validate a TOML file; errors name the file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, EvalError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| EvalError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        Self::from_toml_str_named(&text, &path.display().to_string())
    }

    /// The configuration as TOML, with a header saying where the units and
    /// documentation of every field live.
    pub fn to_toml_string(&self) -> Result<String, EvalError> {
        let mut body =
            toml::to_string(self).map_err(|e| EvalError::ConfigSerialize(e.to_string()))?;
        // TOML has no null: say which optional fields are unset, and how to set them.
        if self.camera.principal_point_px.is_none() {
            insert_after_line(
                &mut body,
                "[camera]",
                "# principal_point_px = [cx, cy]   # optional, pixels; unset = image centre",
            );
        }
        if self.scene.ceiling_height_m.is_none() {
            insert_after_line(
                &mut body,
                "[scene]",
                "# ceiling_height_m = 4.0   # optional, metres; unset = open room",
            );
        }
        if self.trial.start_yaw_rad.is_none() {
            insert_after_line(
                &mut body,
                "[trial]",
                "# start_yaw_rad = 0.0   # optional, radians; unset = face the goal",
            );
        }
        let body = blurnav_core::document_toml(&body, field_doc);
        Ok(format!("{TOML_HEADER}{body}"))
    }
}

/// The doc comment of `key` in `[section]`, for the sections whose
/// structs carry their field documentation at run time.
fn field_doc(section: &str, key: &str) -> Option<&'static str> {
    use blurnav_core::DocumentedFields;
    match section {
        "camera" => ThinLens::get_field_docs(key).ok(),
        _ => section
            .strip_prefix("perception.")
            .and_then(|part| PerceptionConfig::key_doc(part, key)),
    }
}

/// Insert `line` after the first line equal to `after` (nothing if absent).
fn insert_after_line(text: &mut String, after: &str, line: &str) {
    let mut offset = 0;
    for l in text.split_inclusive('\n') {
        offset += l.len();
        if l.trim_end() == after {
            text.insert_str(offset, &format!("{line}\n"));
            return;
        }
    }
}

const TOML_HEADER: &str = "\
# blurnav configuration. Every field is optional: a missing one takes the
# default shown here; an unknown one is an error. Units are in the names
# (_m metres, _px pixels, _s / _us seconds / microseconds, _rad radians,
# _mps metres per second, _hz hertz). Each field is documented on its Rust
# struct: [camera] blurnav_core::ThinLens, [scene] blurnav_scene::ForestParams,
# [render] blurnav_render::RenderConfig, [esim] blurnav_esim::EsimConfig,
# [perception] blurnav_focus::PerceptionConfig, [flight]
# blurnav_nav::FlightConfig, [trial] blurnav_eval::TrialConfig, and the
# baselines' [gt_depth] blurnav_baselines::GtDepthConfig, [flow]
# blurnav_baselines::FlowConfig, [onnx_depth] blurnav_baselines::OnnxDepthConfig.
# Print this file with `blurnav config --print-defaults`; check one with
# `blurnav config --check FILE`.

";

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(text: &str) -> String {
        match BlurnavConfig::from_toml_str(text) {
            Err(EvalError::ConfigInvalid { source, .. }) => source.field,
            other => panic!("expected an invalid-config error for {text:?}, got {other:?}"),
        }
    }

    #[test]
    fn defaults_validate_and_round_trip_through_toml() {
        let c = BlurnavConfig::default();
        c.validate().unwrap();
        let text = c.to_toml_string().unwrap();
        assert!(text.starts_with("# blurnav configuration"));
        for section in [
            "[camera]",
            "[scene]",
            "[render]",
            "[esim]",
            "[perception]",
            "[flight]",
            "[trial]",
            "[gt_depth.near_band]",
            "[flow]",
            "[flow.solver]",
            "[flow.near_band]",
            "[onnx_depth]",
        ] {
            assert!(text.contains(section), "{section} missing from\n{text}");
        }
        let back = BlurnavConfig::from_toml_str(&text).unwrap();
        assert_eq!(back, c);
        assert!(text.contains("[camera]\n# principal_point_px"), "{text}");
        assert!(text.contains("[trial]\n# start_yaw_rad"), "{text}");
        // Set optional fields survive too.
        let mut set = c.clone();
        set.trial.start_yaw_rad = Some(0.25);
        set.camera.principal_point_px = Some([300.0, 200.0]);
        let text = set.to_toml_string().unwrap();
        assert!(!text.contains("# start_yaw_rad"));
        assert_eq!(BlurnavConfig::from_toml_str(&text).unwrap(), set);
    }

    #[test]
    fn bad_values_name_the_field() {
        assert_eq!(field_of("[camera]\nf_number = 0.0"), "camera.f_number");
        assert_eq!(field_of("[camera]\nf_number = -1.6"), "camera.f_number");
        assert_eq!(
            field_of("[camera]\nfocus_distance_m = 0.03"),
            "camera.focus_distance_m"
        );
        assert_eq!(field_of("[camera]\nwidth_px = 0"), "camera.width_px");
        assert_eq!(field_of("[camera]\nheight_px = 0"), "camera.height_px");
        assert_eq!(
            field_of("[flight]\nmax_speed_mps = 0.0"),
            "flight.max_speed_mps"
        );
        assert_eq!(
            field_of("[flight.velocity_pid]\nkp_per_s = -1.0"),
            "flight.velocity_pid.kp_per_s"
        );
        assert_eq!(
            field_of("[trial]\nsensor_subsamples = 1"),
            "trial.sensor_subsamples"
        );
        assert_eq!(
            field_of("[trial]\ncontrol_rate_hz = 0.0"),
            "trial.control_rate_hz"
        );
        assert_eq!(
            field_of("[trial]\ngoal_xy_m = [1.0, nan]"),
            "trial.goal_xy_m[1]"
        );
        assert_eq!(
            field_of("[gt_depth.near_band]\nc_max_px = 0.0"),
            "gt_depth.near_band.c_max_px"
        );
        assert_eq!(field_of("[flow]\ndownsample = 0"), "flow.downsample");
        assert_eq!(
            field_of("[flow.solver]\nsmoothness = -0.3"),
            "flow.solver.smoothness"
        );
    }

    #[test]
    fn unknown_fields_and_sections_are_rejected_by_name() {
        for (text, name) in [
            ("[camera]\nf_numbr = 2.0", "f_numbr"),
            ("[cameraa]\nf_number = 2.0", "cameraa"),
            ("[trial]\nseeed = 3", "seeed"),
            ("[flight]\nmax_sped_mps = 1.0", "max_sped_mps"),
        ] {
            match BlurnavConfig::from_toml_str(text) {
                Err(EvalError::ConfigParse { message, .. }) => {
                    assert!(message.contains(name), "{message}")
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
        // Type errors are parse errors too, not panics.
        assert!(matches!(
            BlurnavConfig::from_toml_str("[camera]\nwidth_px = -3"),
            Err(EvalError::ConfigParse { .. })
        ));
    }

    #[test]
    fn esim_keys_lie_over_a_preset() {
        let d = BlurnavConfig::default();
        assert_eq!(d.esim, DEFAULT_SENSOR.config(INDOOR_LUX));
        assert_eq!(d.trial.latency_us, DEFAULT_LATENCY_US);
        let esim = |text: &str| BlurnavConfig::from_toml_str(text).unwrap().esim;
        assert_eq!(esim(""), d.esim);
        assert_eq!(esim("[esim]\npreset = \"ideal\""), EsimConfig::default());
        let noisy = esim("[esim]\npreset = \"v2e-noisy\"\nthreshold_sigma = 0.01");
        assert_eq!(
            noisy,
            EsimConfig {
                threshold_sigma: 0.01,
                ..SensorPreset::V2eNoisy.config(INDOOR_LUX)
            }
        );
        // A nested key keeps the preset's other nested keys.
        let shot = esim("[esim.noise]\nshot_rate_hz = 2.0");
        assert_eq!(shot.noise.shot_rate_hz, 2.0);
        assert_eq!(
            shot.noise.hot_pixel_fraction,
            d.esim.noise.hot_pixel_fraction
        );
        assert_eq!(esim("[esim]\nscene_lux = 50").lowpass_cutoff_hz, 150.0);
        // The full section written back reads as itself.
        let text = BlurnavConfig {
            esim: noisy.clone(),
            ..BlurnavConfig::default()
        }
        .to_toml_string()
        .unwrap();
        assert_eq!(BlurnavConfig::from_toml_str(&text).unwrap().esim, noisy);
        for (text, needle) in [
            ("[esim]\npreset = \"dvxplorr\"", "dvxplorr"),
            ("[esim]\npreset = 3", "preset"),
            ("[esim]\nscene_lux = -1.0", "scene_lux"),
            ("[esim]\nthreshold_sgma = 0.1", "threshold_sgma"),
        ] {
            match BlurnavConfig::from_toml_str(text) {
                Err(EvalError::ConfigParse { message, .. }) => {
                    assert!(message.contains(needle), "{text}: {message}")
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
        assert_eq!(field_of("[trial]\nlatency_us = -1"), "trial.latency_us");
        assert_eq!(
            TrialConfig::default().command_delay_us(1000),
            1000 + DEFAULT_LATENCY_US
        );
    }

    #[test]
    fn load_names_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, "[camera]\nf_number = 0\n").unwrap();
        let err = BlurnavConfig::load(&path).unwrap_err().to_string();
        assert!(
            err.contains("bad.toml") && err.contains("camera.f_number"),
            "{err}"
        );
        let err = BlurnavConfig::load(dir.path().join("missing.toml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing.toml"), "{err}");
    }
}
