//! Configuration of the `onnx-depth` method. Always compiled (plain serde,
//! no runtime): a configuration file with an `[onnx_depth]` section parses
//! and validates in every build, and a build without the `onnx` feature
//! can say exactly why the method does not run.

use std::path::PathBuf;

use blurnav_core::{ConfigError, check_positive};
use serde::{Deserialize, Serialize};

use crate::NearBand;

/// Memory layout of the network's input tensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TensorLayout {
    /// `[1, channels, height, width]` (PyTorch exports, MiDaS). Default.
    #[default]
    Nchw,
    /// `[1, height, width, channels]` (TensorFlow exports).
    Nhwc,
}

/// What the network's output means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum OutputKind {
    /// Inverse depth / disparity, larger = nearer (MiDaS, DPT). Default.
    /// Inverse depth in 1/m = `output_scale · raw + output_shift`.
    #[default]
    InverseDepth,
    /// Depth, larger = farther (metric models). Depth in metres =
    /// `output_scale · raw + output_shift`.
    Depth,
}

/// How the inverse-depth map becomes a mask.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ThresholdMode {
    /// Relative: the `top_fraction` of pixels with the largest inverse
    /// depth are obstacles. Needs no calibration (MiDaS is only defined up
    /// to scale and shift) but always marks that share, even when nothing
    /// is near. Default.
    #[default]
    TopFraction,
    /// Metric: obstacle where the calibrated inverse depth exceeds
    /// `1 / near_limit` (the same band as `gt-depth`). Needs a metric model
    /// or `output_scale`/`output_shift` calibrated for this camera.
    NearBand,
}

/// Configuration of the `onnx-depth` method. Defaults fit MiDaS v2.1 small
/// (`midas_v21_small_256.onnx`: 256×256 RGB NCHW input, ImageNet
/// normalisation, relative inverse depth out).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OnnxDepthConfig {
    /// Path of the `.onnx` file. Default empty: must be set (when no model
    /// is given the benchmark reports the row as "not run: no model").
    pub model_path: PathBuf,
    /// Network input width, pixels. Default 256.
    pub input_width_px: u32,
    /// Network input height, pixels. Default 256.
    pub input_height_px: u32,
    /// Input channels: 3 (the grey luminance repeated as RGB) or 1.
    /// Default 3.
    pub input_channels: u32,
    /// Input tensor layout. Default `nchw`.
    pub layout: TensorLayout,
    /// Multiplies the renderer's linear luminance before it is clipped to
    /// [0, 1] (dimensionless). Default 1.0.
    pub exposure: f32,
    /// Apply the sRGB transfer curve to the clipped luminance (networks
    /// are trained on display-encoded photos; the renderer's luminance is
    /// linear). Default true.
    pub srgb_encode: bool,
    /// Per-channel mean subtracted after encoding (values in [0, 1]).
    /// Default ImageNet's `[0.485, 0.456, 0.406]`; with one channel only
    /// the first is used.
    pub mean: [f32; 3],
    /// Per-channel standard deviation divided by after the mean. Default
    /// ImageNet's `[0.229, 0.224, 0.225]`.
    pub std: [f32; 3],
    /// What the output means. Default `inverse-depth`.
    pub output_kind: OutputKind,
    /// Scale applied to the raw output (see [`OutputKind`]; 1/m per unit
    /// for inverse depth, m per unit for depth). Default 1.0.
    pub output_scale: f32,
    /// Shift added after the scale (same unit). Default 0.0.
    pub output_shift: f32,
    /// How the mask is thresholded. Default `top-fraction`.
    pub threshold: ThresholdMode,
    /// Share of pixels marked as obstacle in `top-fraction` mode, in
    /// [0, 1]. Default 0.2.
    pub top_fraction: f64,
    /// The near band for `near-band` mode. Default f/1.6, `c_max` = 1 px.
    pub near_band: NearBand,
}

impl Default for OnnxDepthConfig {
    fn default() -> Self {
        Self {
            model_path: PathBuf::new(),
            input_width_px: 256,
            input_height_px: 256,
            input_channels: 3,
            layout: TensorLayout::Nchw,
            exposure: 1.0,
            srgb_encode: true,
            mean: [0.485, 0.456, 0.406],
            std: [0.229, 0.224, 0.225],
            output_kind: OutputKind::InverseDepth,
            output_scale: 1.0,
            output_shift: 0.0,
            threshold: ThresholdMode::TopFraction,
            top_fraction: 0.2,
            near_band: NearBand::default(),
        }
    }
}

impl OnnxDepthConfig {
    /// Check every field (the file's existence is checked when loading).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.model_path.as_os_str().is_empty() {
            return Err(ConfigError::new(
                "model_path",
                "must name an .onnx file, got nothing",
            ));
        }
        for (field, v) in [
            ("input_width_px", self.input_width_px),
            ("input_height_px", self.input_height_px),
        ] {
            if v == 0 {
                return Err(ConfigError::new(field, "must be at least 1, got 0"));
            }
        }
        if !matches!(self.input_channels, 1 | 3) {
            return Err(ConfigError::new(
                "input_channels",
                format!("must be 1 or 3, got {}", self.input_channels),
            ));
        }
        check_positive("exposure", f64::from(self.exposure))?;
        for (c, (&m, &s)) in self.mean.iter().zip(&self.std).enumerate() {
            if !m.is_finite() {
                return Err(ConfigError::new(
                    format!("mean[{c}]"),
                    format!("must be finite, got {m}"),
                ));
            }
            check_positive(&format!("std[{c}]"), f64::from(s))?;
        }
        check_positive("output_scale", f64::from(self.output_scale))?;
        if !self.output_shift.is_finite() {
            return Err(ConfigError::new(
                "output_shift",
                format!("must be finite, got {}", self.output_shift),
            ));
        }
        if !(0.0..=1.0).contains(&self.top_fraction) {
            return Err(ConfigError::new(
                "top_fraction",
                format!("must lie in [0, 1], got {}", self.top_fraction),
            ));
        }
        self.near_band.validate().map_err(|e| e.within("near_band"))
    }
}
