//! # blurnav-baselines
//!
//! The obstacle maps the benchmark's baseline methods feed to the shared
//! policy. Every method ends in the same thing: an [`Image<u8>`](blurnav_core::Image) at the
//! camera's resolution, 1 = near obstacle, 0 = free. They differ only in
//! where "near" comes from:
//!
//! - [`GtDepthObstacles`] (`gt-depth`): the renderer's z-depth, obstacle
//!   nearer than `Z_f + DoF/2` — exactly the in-focus band the defocus
//!   method sees at f/1.6 ([`NearBand`]). Its trajectory is the reference
//!   for path-length increase.
//! - [`FlowObstacles`] (`flow`): classical dense optical flow
//!   ([`HornSchunck`], coarse-to-fine with warping, at ¼ resolution) between
//!   two consecutive f/22 frames, de-rotated with the known body rates
//!   ([`BodyMotion`]); what is left is translational parallax, which gives
//!   inverse depth relative to the focus of expansion. Near the focus of
//!   expansion parallax vanishes for every depth: those pixels are
//!   ambiguous and marked per [`AmbiguousAs`] (obstacle by default).
//! - `OnnxDepth` (`onnx-depth`, cargo feature `onnx`): a user-supplied
//!   monocular depth network (e.g. MiDaS v2.1 small) run by tract, with its
//!   input and output conventions in `OnnxDepthConfig`.
//!
//! Each takes a serde config (`validate()` names the bad field), is built
//! once for a [`ThinLens`](blurnav_core::ThinLens), and then `compute`s into a caller-owned mask,
//! reusing its buffers from step to step.
//!
//! ```
//! use blurnav_baselines::{BodyMotion, FlowConfig, FlowObstacles, GtDepthConfig, GtDepthObstacles};
//! use blurnav_core::{DVec3, Image, ThinLens};
//!
//! // The default camera cropped to 64×48 (same 56.25 µm pixels).
//! let lens = ThinLens { width_px: 64, height_px: 48, sensor_width_m: 64.0 * 56.25e-6, ..ThinLens::default() };
//! let mut mask = Image::default();
//!
//! // Ground truth: a trunk 1 m away on the left half, a wall at 5 m elsewhere.
//! let gt = GtDepthObstacles::new(&GtDepthConfig::default(), &lens)?;
//! assert!((gt.near_limit_m() - 1.6653).abs() < 1e-3);
//! let mut depth = Image::new(64, 48, 5.0f32);
//! for y in 0..48 {
//!     depth.row_mut(y)[..32].fill(1.0);
//! }
//! assert_eq!(gt.compute(&depth, &mut mask)?, 32 * 48);
//! assert_eq!((*mask.at(0, 0), *mask.at(63, 0)), (1, 0));
//!
//! // Flow: two frames 50 ms apart while flying forward at 1 m/s. A
//! // textureless scene shows no parallax, so nothing is found near, except
//! // within ~17 px of the focus of expansion (the image centre), where even
//! // a surface at the near limit would move by less than 0.5 px: ambiguous,
//! // marked as obstacle by default.
//! let mut flow = FlowObstacles::new(&FlowConfig::default(), &lens)?;
//! let frame = Image::new(64, 48, 0.3f32);
//! let motion = BodyMotion { velocity_mps: DVec3::X, ..BodyMotion::default() };
//! flow.compute(&frame, &frame, &motion, 0.05, &mut mask)?;
//! assert_eq!((*mask.at(32, 24), *mask.at(2, 2), *mask.at(61, 45)), (1, 0, 0));
//! # Ok::<(), blurnav_baselines::BaselineError>(())
//! ```

mod band;
mod error;
mod flow;
mod gt_depth;
#[cfg(feature = "onnx")]
mod onnx;
mod onnx_config;
#[cfg(feature = "onnx")]
mod resample;

pub use band::NearBand;
pub use error::BaselineError;
pub use flow::{
    AmbiguousAs, BodyMotion, FlowConfig, FlowObstacles, HornSchunck, HornSchunckConfig,
};
pub use gt_depth::{GtDepthConfig, GtDepthObstacles};
#[cfg(feature = "onnx")]
pub use onnx::OnnxDepth;
pub use onnx_config::{OnnxDepthConfig, OutputKind, TensorLayout, ThresholdMode};
