//! The `onnx-depth` method: a user-supplied monocular depth network run by
//! tract (pure Rust), its output turned into the obstacle mask.

use std::sync::Arc;

use blurnav_core::{Image, ThinLens};
use tract_onnx::prelude::{
    DatumExt, Framework, InferenceModelExt, IntoRunnable, IntoTensor, Tensor, TypedRunnableModel,
    tvec,
};

use crate::BaselineError;
use crate::error::{check_finite_frame, check_image};
use crate::onnx_config::{OnnxDepthConfig, OutputKind, TensorLayout, ThresholdMode};
use crate::resample::Resampler;

/// Obstacle mask from a learned monocular depth network.
///
/// Per step: resample the camera's luminance to the network's input size
/// (antialiased), clip, sRGB-encode, normalise, pack in the configured
/// layout; run the network; read its output (any shape `[1, …, 1, H, W]`)
/// as inverse depth; resample that to the camera resolution; threshold.
/// Non-finite outputs (and non-positive depths) count as obstacles. Our
/// buffers are reused; tract allocates its own tensors inside each run.
///
/// ```
/// use blurnav_baselines::{OnnxDepth, OnnxDepthConfig};
/// use blurnav_core::{Image, ThinLens};
///
/// // The test model: inverse depth = 1 / (input + 0.1), 32×24 input; fed
/// // plain luminance (no sRGB curve, no ImageNet normalisation).
/// let config = OnnxDepthConfig {
///     model_path: concat!(env!("CARGO_MANIFEST_DIR"), "/testdata/tiny_inverse_luminance_nchw.onnx").into(),
///     input_width_px: 32,
///     input_height_px: 24,
///     srgb_encode: false,
///     mean: [0.0; 3],
///     std: [1.0; 3],
///     top_fraction: 0.5,
///     ..OnnxDepthConfig::default()
/// };
/// let lens = ThinLens { width_px: 64, height_px: 48, ..ThinLens::default() };
/// let mut onnx = OnnxDepth::new(&config, &lens)?;
/// let mut frame = Image::new(64, 48, 0.9f32);
/// for y in 0..48 {
///     frame.row_mut(y)[..32].fill(0.05); // dark = "near" for this model
/// }
/// let mut mask = Image::default();
/// onnx.compute(&frame, &mut mask)?;
/// assert_eq!((*mask.at(5, 10), *mask.at(60, 10)), (1, 0));
/// # Ok::<(), blurnav_baselines::BaselineError>(())
/// ```
#[derive(Debug, Clone)]
pub struct OnnxDepth {
    config: OnnxDepthConfig,
    model: Arc<TypedRunnableModel>,
    width: usize,
    height: usize,
    inv_near_limit: f32,
    to_input: Resampler,
    to_camera: Option<Resampler>,
    small: Image<f32>,
    input: Vec<f32>,
    output: Vec<f32>,
    inverse_depth: Image<f32>,
    scratch: Vec<f32>,
    threshold_per_m: f32,
}

impl OnnxDepth {
    /// Load and optimise the model for the camera `lens`'s resolution.
    pub fn new(config: &OnnxDepthConfig, lens: &ThinLens) -> Result<Self, BaselineError> {
        config.validate()?;
        lens.validate().map_err(|e| e.within("camera"))?;
        let (iw, ih, ic) = (
            config.input_width_px as usize,
            config.input_height_px as usize,
            config.input_channels as usize,
        );
        let shape = match config.layout {
            TensorLayout::Nchw => [1, ic, ih, iw],
            TensorLayout::Nhwc => [1, ih, iw, ic],
        };
        let model_error = |e: tract_onnx::prelude::TractError| BaselineError::Model {
            path: config.model_path.clone(),
            reason: format!("{e:#}"),
        };
        let model = tract_onnx::onnx()
            .model_for_path(&config.model_path)
            .map_err(model_error)?
            .with_input_fact(0, f32::fact(shape).into())
            .map_err(model_error)?
            .into_optimized()
            .map_err(model_error)?
            .into_runnable()
            .map_err(model_error)?;
        let (width, height) = (lens.width_px as usize, lens.height_px as usize);
        Ok(Self {
            config: config.clone(),
            model,
            width,
            height,
            inv_near_limit: (1.0 / config.near_band.near_limit_m(lens)) as f32,
            to_input: Resampler::new(width, height, iw, ih),
            to_camera: None,
            small: Image::new(iw, ih, 0.0),
            input: vec![0.0; iw * ih * ic],
            output: Vec::new(),
            inverse_depth: Image::new(width, height, 0.0),
            scratch: Vec::with_capacity(width * height),
            threshold_per_m: f32::INFINITY,
        })
    }

    /// The last step's inverse depth at the camera resolution, in the
    /// output's calibrated unit (1/m when `output_scale` is calibrated,
    /// relative otherwise); NaN where the network gave no usable value.
    pub fn inverse_depth(&self) -> &Image<f32> {
        &self.inverse_depth
    }

    /// The inverse-depth threshold the last step used (obstacle where
    /// strictly above it, or at it in `top-fraction` mode).
    pub fn threshold(&self) -> f32 {
        self.threshold_per_m
    }

    /// One step on the camera's linear `luminance`; writes the mask (1 =
    /// obstacle) and returns the number of obstacle pixels.
    pub fn compute(
        &mut self,
        luminance: &Image<f32>,
        mask: &mut Image<u8>,
    ) -> Result<usize, BaselineError> {
        check_image("luminance", luminance, self.width, self.height)?;
        check_finite_frame("luminance", &luminance.data)?;
        self.to_input.run(&luminance.data, &mut self.small);
        self.pack_input();
        self.run_model()?;
        self.convert_output();
        Ok(self.threshold_into(mask))
    }

    fn pack_input(&mut self) {
        let c = &self.config;
        let channels = c.input_channels as usize;
        let plane = self.small.len();
        for (p, &l) in self.small.data.iter().enumerate() {
            let mut v = (l * c.exposure).clamp(0.0, 1.0);
            if c.srgb_encode {
                v = srgb_encode(v);
            }
            for ch in 0..channels {
                let value = (v - c.mean[ch]) / c.std[ch];
                let at = match c.layout {
                    TensorLayout::Nchw => ch * plane + p,
                    TensorLayout::Nhwc => p * channels + ch,
                };
                self.input[at] = value;
            }
        }
    }

    fn run_model(&mut self) -> Result<(), BaselineError> {
        let c = &self.config;
        let model_error = |reason: String| BaselineError::Model {
            path: c.model_path.clone(),
            reason,
        };
        let (iw, ih, ic) = (
            c.input_width_px as usize,
            c.input_height_px as usize,
            c.input_channels as usize,
        );
        let shape = match c.layout {
            TensorLayout::Nchw => [1, ic, ih, iw],
            TensorLayout::Nhwc => [1, ih, iw, ic],
        };
        let tensor =
            Tensor::from_shape(&shape, &self.input).map_err(|e| model_error(format!("{e:#}")))?;
        let outputs = self
            .model
            .run(tvec!(tensor.into_tensor().into()))
            .map_err(|e| model_error(format!("{e:#}")))?;
        let Some(out) = outputs.first() else {
            return Err(model_error("the model has no output".into()));
        };
        let view = out
            .to_plain_array_view::<f32>()
            .map_err(|e| model_error(format!("output is not f32: {e:#}")))?;
        let dims = view.shape();
        let n = dims.len();
        if n < 2 || dims[..n - 2].iter().any(|&d| d != 1) || dims[n - 1] == 0 || dims[n - 2] == 0 {
            return Err(model_error(format!(
                "output shape {dims:?} is not [1, …, 1, height, width]"
            )));
        }
        let (oh, ow) = (dims[n - 2], dims[n - 1]);
        self.output.clear();
        self.output.extend(view.iter().copied());
        if self
            .to_camera
            .as_ref()
            .is_none_or(|r| r.source_size() != (ow, oh))
        {
            self.to_camera = Some(Resampler::new(ow, oh, self.width, self.height));
        }
        Ok(())
    }

    fn convert_output(&mut self) {
        let c = &self.config;
        for v in &mut self.output {
            let calibrated = c.output_scale * *v + c.output_shift;
            *v = match c.output_kind {
                OutputKind::InverseDepth => calibrated,
                OutputKind::Depth if calibrated > 0.0 => 1.0 / calibrated,
                OutputKind::Depth => f32::NAN,
            };
        }
        if let Some(r) = self.to_camera.as_mut() {
            r.run(&self.output, &mut self.inverse_depth);
        }
    }

    fn threshold_into(&mut self, mask: &mut Image<u8>) -> usize {
        let n = self.inverse_depth.len();
        self.threshold_per_m = match self.config.threshold {
            ThresholdMode::NearBand => self.inv_near_limit,
            ThresholdMode::TopFraction => {
                let k = (self.config.top_fraction * n as f64).round() as usize;
                if k == 0 {
                    f32::INFINITY
                } else {
                    // NaN ranks as nearest (it is marked an obstacle anyway).
                    self.scratch.clear();
                    self.scratch.extend(
                        self.inverse_depth
                            .data
                            .iter()
                            .map(|v| if v.is_nan() { f32::INFINITY } else { *v }),
                    );
                    let (_, kth, _) = self.scratch.select_nth_unstable_by(n - k, f32::total_cmp);
                    *kth
                }
            }
        };
        let (thr, inclusive) = (
            self.threshold_per_m,
            self.config.threshold == ThresholdMode::TopFraction,
        );
        mask.reset(self.width, self.height, 0);
        let mut count = 0;
        for (m, &v) in mask.data.iter_mut().zip(&self.inverse_depth.data) {
            let near = v.is_nan() || v > thr || (inclusive && v == thr);
            *m = u8::from(near);
            count += usize::from(near);
        }
        count
    }
}

/// The sRGB transfer curve (IEC 61966-2-1) for a linear value in [0, 1].
fn srgb_encode(linear: f32) -> f32 {
    if linear <= 0.003_130_8 {
        12.92 * linear
    } else {
        1.055 * linear.powf(1.0 / 2.4) - 0.055
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb_curve_matches_the_standard() {
        assert_eq!(srgb_encode(0.0), 0.0);
        assert!((srgb_encode(1.0) - 1.0).abs() < 1e-6);
        assert!((srgb_encode(0.5) - 0.735_357).abs() < 1e-5);
        // Continuous at the knee.
        let (a, b) = (srgb_encode(0.003_130_7), srgb_encode(0.003_130_9));
        assert!((a - b).abs() < 1e-5, "{a} {b}");
    }

    #[test]
    fn validation_names_the_field() {
        let ok = OnnxDepthConfig {
            model_path: "m.onnx".into(),
            ..OnnxDepthConfig::default()
        };
        assert!(ok.validate().is_ok());
        let bad = OnnxDepthConfig {
            top_fraction: 1.5,
            ..ok.clone()
        };
        assert_eq!(bad.validate().unwrap_err().field, "top_fraction");
        let bad = OnnxDepthConfig {
            std: [0.2, 0.0, 0.2],
            ..ok.clone()
        };
        assert_eq!(bad.validate().unwrap_err().field, "std[1]");
        let bad = OnnxDepthConfig {
            input_width_px: 0,
            ..ok
        };
        assert_eq!(bad.validate().unwrap_err().field, "input_width_px");
    }
}
