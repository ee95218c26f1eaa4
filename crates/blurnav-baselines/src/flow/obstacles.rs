use blurnav_core::{ConfigError, DVec3, Image, ThinLens};
use serde::{Deserialize, Serialize};

use super::motion::{BodyMotion, body_to_camera, check_dt};
use super::{HornSchunck, HornSchunckConfig};
use crate::error::{check_finite_frame, check_image};
use crate::{BaselineError, NearBand};

/// What to call a pixel whose depth the flow cannot tell: near the focus of
/// expansion (and everywhere when the robot does not translate) the
/// parallax of an obstacle at the near limit is smaller than the flow's
/// accuracy, so a near and a far surface look alike there.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum AmbiguousAs {
    /// Mark it as an obstacle (the default): the focus of expansion is
    /// where the robot is heading, and a trunk dead ahead is exactly what
    /// flow cannot see, so the conservative choice is not to fly into it.
    #[default]
    Obstacle,
    /// Mark it as free: trusts the policy's other cues (goal bearing,
    /// neighbouring columns) and avoids a permanent blob dead ahead.
    Free,
}

/// Configuration of the `flow` method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FlowConfig {
    /// Flow is computed on frames box-averaged by this factor (1/4 of
    /// 640×480 = 160×120 by default), which keeps a step within a 20 Hz
    /// loop's budget; the mask is scaled back to the camera resolution.
    /// Dimensionless, ≥ 1. Default 4.
    pub downsample: u32,
    /// The Horn–Schunck solver (smoothness, pyramid, iterations).
    pub solver: HornSchunckConfig,
    /// Smallest translational flow, in camera pixels over one frame
    /// interval, that a surface at the near limit must produce at a pixel
    /// for that pixel's depth to be judged; below it the pixel is
    /// ambiguous (see `ambiguous_as`). Default 0.5 px (≈ 0.1 px at the
    /// default 1/4 flow resolution, the solver's accuracy).
    pub min_parallax_px: f64,
    /// How ambiguous pixels (focus-of-expansion neighbourhood, no
    /// translation) enter the mask. Default `obstacle`.
    pub ambiguous_as: AmbiguousAs,
    /// The near band: obstacle where the estimated depth < `Z_f + DoF/2`.
    /// Default f/1.6, `c_max` = 1 px (1.6653 m with the default lens).
    pub near_band: NearBand,
}

impl Default for FlowConfig {
    fn default() -> Self {
        Self {
            downsample: 4,
            solver: HornSchunckConfig::default(),
            min_parallax_px: 0.5,
            ambiguous_as: AmbiguousAs::Obstacle,
            near_band: NearBand::default(),
        }
    }
}

impl FlowConfig {
    /// Check every field; paths are relative (`solver.smoothness`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.downsample == 0 {
            return Err(ConfigError::new("downsample", "must be at least 1, got 0"));
        }
        self.solver.validate().map_err(|e| e.within("solver"))?;
        if !(self.min_parallax_px.is_finite() && self.min_parallax_px >= 0.0) {
            return Err(ConfigError::new(
                "min_parallax_px",
                format!("must be a finite number ≥ 0, got {}", self.min_parallax_px),
            ));
        }
        self.near_band.validate().map_err(|e| e.within("near_band"))
    }
}

/// Obstacle mask from dense optical flow between two consecutive frames.
///
/// Per step: box-average both frames by `downsample`, run Horn–Schunck,
/// subtract the flow the known camera rotation causes (exact, from the
/// rotation over the interval, independent of depth), and read inverse
/// depth from what remains. For a static scene and camera translation `T`
/// (camera frame, m/s) a pixel at `(x, y)` relative to the principal point
/// moves by `d/Z` with `d = (x·T_z − f·T_x, y·T_z − f·T_y)·dt` (exactly, for
/// pure translation, with `Z` the depth at the later frame); for forward
/// flight `|d| = r·v·dt` with `r` the distance to the focus of expansion.
/// The inverse depth is the least-squares `1/Z = (flow·d)/|d|²`, which
/// uses only the flow component along the expected direction. Obstacle
/// where `1/Z > 1/near_limit`; pixels where `|d|/near_limit <
/// min_parallax_px` are ambiguous (see [`AmbiguousAs`]).
#[derive(Debug, Clone)]
pub struct FlowObstacles {
    config: FlowConfig,
    width: usize,
    height: usize,
    focal_px: f64,
    principal_px: [f64; 2],
    near_limit_m: f64,
    first: Image<f32>,
    second: Image<f32>,
    solver: HornSchunck,
    residual_u_px: Image<f32>,
    residual_v_px: Image<f32>,
    inverse_depth_per_m: Image<f32>,
    coarse_mask: Image<u8>,
}

impl FlowObstacles {
    /// Validate `config` for the camera `lens` (the frames' resolution and
    /// intrinsics).
    pub fn new(config: &FlowConfig, lens: &ThinLens) -> Result<Self, BaselineError> {
        config.validate()?;
        lens.validate().map_err(|e| e.within("camera"))?;
        let (width, height) = (lens.width_px as usize, lens.height_px as usize);
        let s = config.downsample as usize;
        if width / s < 8 || height / s < 8 {
            return Err(ConfigError::new(
                "downsample",
                format!(
                    "leaves fewer than 8×8 flow pixels at {width}×{height} px (got {}, at most {})",
                    config.downsample,
                    width.min(height) / 8
                ),
            )
            .into());
        }
        let (cw, ch) = (width / s, height / s);
        Ok(Self {
            config: config.clone(),
            width,
            height,
            focal_px: lens.focal_length_px(),
            principal_px: lens.principal_point(),
            near_limit_m: config.near_band.near_limit_m(lens),
            first: Image::new(cw, ch, 0.0),
            second: Image::new(cw, ch, 0.0),
            solver: HornSchunck::new(config.solver.clone())?,
            residual_u_px: Image::new(cw, ch, 0.0),
            residual_v_px: Image::new(cw, ch, 0.0),
            inverse_depth_per_m: Image::new(cw, ch, f32::NAN),
            coarse_mask: Image::new(cw, ch, 0),
        })
    }

    /// The depth below which a pixel is an obstacle, metres.
    pub fn near_limit_m(&self) -> f64 {
        self.near_limit_m
    }

    /// Resolution the flow is computed at, `(width, height)` pixels.
    pub fn flow_resolution(&self) -> (usize, usize) {
        (self.first.width, self.first.height)
    }

    /// The last step's inverse depth at the flow resolution, 1/m, NaN where
    /// ambiguous. Negative values (flow against the expected direction) are
    /// noise or independently moving things and count as free.
    pub fn inverse_depth_per_m(&self) -> &Image<f32> {
        &self.inverse_depth_per_m
    }

    /// The last step's de-rotated flow at the flow resolution, in camera
    /// pixels: `(horizontal, vertical)`.
    pub fn residual_flow_px(&self) -> (&Image<f32>, &Image<f32>) {
        (&self.residual_u_px, &self.residual_v_px)
    }

    /// The last step's raw (not de-rotated) flow at the flow resolution in
    /// flow pixels, horizontal and vertical, row-major.
    pub fn raw_flow(&self) -> (&[f32], &[f32]) {
        (self.solver.flow_u(), self.solver.flow_v())
    }

    /// One step: frames `previous` and `current` (camera resolution, linear
    /// luminance, `dt_s` seconds apart), the body `motion` between them;
    /// writes the camera-resolution mask (1 = obstacle) and returns the
    /// number of obstacle pixels. Allocates nothing after the first call.
    pub fn compute(
        &mut self,
        previous: &Image<f32>,
        current: &Image<f32>,
        motion: &BodyMotion,
        dt_s: f64,
        mask: &mut Image<u8>,
    ) -> Result<usize, BaselineError> {
        check_image("previous frame", previous, self.width, self.height)?;
        check_image("current frame", current, self.width, self.height)?;
        check_finite_frame("previous frame", &previous.data)?;
        check_finite_frame("current frame", &current.data)?;
        check_dt(dt_s)?;
        motion.validate()?;
        let s = self.config.downsample as usize;
        box_down(previous, s, &mut self.first);
        box_down(current, s, &mut self.second);
        self.solver.compute(&self.first, &self.second)?;
        self.interpret(motion, dt_s);
        Ok(self.write_mask(mask))
    }

    /// De-rotate the flow and turn it into inverse depth and a coarse mask.
    fn interpret(&mut self, motion: &BodyMotion, dt_s: f64) {
        let s = self.config.downsample as f64;
        let f = self.focal_px;
        let [cx, cy] = self.principal_px;
        let rot_t = motion.camera_rotation(dt_s).transpose();
        let t: DVec3 = body_to_camera(motion.velocity_mps) * dt_s;
        let inv_limit = 1.0 / self.near_limit_m;
        let min_d = self.config.min_parallax_px * self.near_limit_m;
        let ambiguous = u8::from(self.config.ambiguous_as == AmbiguousAs::Obstacle);
        let (cw, ch) = (self.first.width, self.first.height);
        let (flow_u, flow_v) = (self.solver.flow_u(), self.solver.flow_v());
        for j in 0..ch {
            let py = (j as f64 + 0.5) * s;
            for i in 0..cw {
                let k = j * cw + i;
                let px = (i as f64 + 0.5) * s;
                let (x, y) = (px - cx, py - cy);
                // Where the rotation alone would carry this pixel.
                let q = rot_t * DVec3::new(x / f, y / f, 1.0);
                let du = f64::from(flow_u[k]) * s;
                let dv = f64::from(flow_v[k]) * s;
                let (ru, rv, rotation_ok) = if q.z > 1e-6 {
                    (du - (f * q.x / q.z - x), dv - (f * q.y / q.z - y), true)
                } else {
                    (du, dv, false)
                };
                self.residual_u_px.data[k] = ru as f32;
                self.residual_v_px.data[k] = rv as f32;
                let dx = x * t.z - f * t.x;
                let dy = y * t.z - f * t.y;
                let d2 = dx * dx + dy * dy;
                let (inv_z, label) = if rotation_ok && d2 > 0.0 && d2 >= min_d * min_d {
                    let inv_z = (ru * dx + rv * dy) / d2;
                    (inv_z as f32, u8::from(inv_z > inv_limit))
                } else {
                    (f32::NAN, ambiguous)
                };
                self.inverse_depth_per_m.data[k] = inv_z;
                self.coarse_mask.data[k] = label;
            }
        }
    }

    /// Nearest-neighbour upsampling of the coarse mask; the pixels past the
    /// last full block (when the size is not a multiple of `downsample`)
    /// take the last block's value.
    fn write_mask(&self, mask: &mut Image<u8>) -> usize {
        let s = self.config.downsample as usize;
        let (cw, ch) = (self.coarse_mask.width, self.coarse_mask.height);
        mask.reset(self.width, self.height, 0);
        let mut count = 0;
        for (y, row) in mask.data.chunks_exact_mut(self.width).enumerate() {
            let crow = self.coarse_mask.row((y / s).min(ch - 1));
            for (i, block) in row.chunks_mut(s).enumerate() {
                let value = crow[i.min(cw - 1)];
                block.fill(value);
                count += usize::from(value) * block.len();
            }
        }
        count
    }
}

/// Mean over `s × s` blocks into `out` (already sized `⌊w/s⌋ × ⌊h/s⌋`).
fn box_down(src: &Image<f32>, s: usize, out: &mut Image<f32>) {
    let norm = 1.0 / (s * s) as f32;
    let (cw, ch) = (out.width, out.height);
    for j in 0..ch {
        let out_row = &mut out.data[j * cw..(j + 1) * cw];
        out_row.fill(0.0);
        for r in 0..s {
            let row = &src.row(j * s + r)[..cw * s];
            for (o, block) in out_row.iter_mut().zip(row.chunks_exact(s)) {
                *o += block.iter().sum::<f32>();
            }
        }
        for o in out_row.iter_mut() {
            *o *= norm;
        }
    }
}
