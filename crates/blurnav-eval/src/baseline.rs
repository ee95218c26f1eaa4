//! Map sources of the frame-based baselines (`gt-depth`, `flow`,
//! `onnx-depth`): render through the f/22 lens, turn the frame into an
//! obstacle mask with `blurnav-baselines`, and hand the mask to the same
//! policy the event methods use ([`command_from_obstacle_mask`]).

use std::time::Instant;

use blurnav_baselines::{BodyMotion, FlowConfig, FlowObstacles, GtDepthConfig, GtDepthObstacles};
use blurnav_core::{CameraPose, Image, ThinLens};
use blurnav_focus::{Command, PerceptionConfig, PolicyState, command_from_obstacle_mask};
use blurnav_render::{Frame, Renderer};
use blurnav_scene::Scene;

use crate::method::{MapSource, Method, Observation, Snapshot, WindowMotion};
use crate::{BlurnavConfig, EvalError};

/// What every frame-based source shares: the f/22 renderer and its frame,
/// the obstacle mask, and the shared policy with its memory.
struct FrameMethod {
    renderer: Renderer,
    frame: Frame,
    mask: Image<u8>,
    lens: ThinLens,
    perception: PerceptionConfig,
    policy: PolicyState,
    last_target_px: Option<[f32; 2]>,
}

impl FrameMethod {
    fn new(config: &BlurnavConfig, method: Method) -> Result<Self, EvalError> {
        let lens = config.camera.with_f_number(method.f_number(config));
        let renderer = Renderer::new(&lens, &config.render)?;
        let (w, h) = (lens.width_px as usize, lens.height_px as usize);
        Ok(Self {
            renderer,
            frame: Frame::new(w, h),
            mask: Image::new(w, h, 0),
            lens,
            perception: config.perception.clone(),
            policy: PolicyState::with_capacity(w),
            last_target_px: None,
        })
    }

    /// Render the frame at `pose`; returns the wall-clock time, µs.
    fn render(&mut self, scene: &Scene, pose: &CameraPose) -> Result<f64, EvalError> {
        let started = Instant::now();
        self.renderer.render(scene, pose, &mut self.frame)?;
        Ok(started.elapsed().as_secs_f64() * 1e6)
    }

    /// Render only the depth at `pose` (no shading, no depth of field);
    /// returns the wall-clock time, µs.
    fn render_depth(&mut self, scene: &Scene, pose: &CameraPose) -> Result<f64, EvalError> {
        let started = Instant::now();
        self.renderer
            .render_depth(scene, pose, &mut self.frame.depth_m)?;
        Ok(started.elapsed().as_secs_f64() * 1e6)
    }

    /// The shared policy on the current mask, as this step's observation
    /// (`started`: when the map step began; `pixels`: pixels it read).
    fn observation(
        &mut self,
        goal_bearing_rad: (f64, f64),
        started: Instant,
        render_us: f64,
        pixels: usize,
    ) -> Observation {
        let command = self.command(goal_bearing_rad);
        Observation {
            command,
            events_in_window: pixels,
            perception_us: started.elapsed().as_secs_f64() * 1e6,
            render_us,
            emulate_us: 0.0,
        }
    }

    /// The shared policy on the current mask.
    fn command(&mut self, goal_bearing_rad: (f64, f64)) -> Command {
        let command = command_from_obstacle_mask(
            &self.mask,
            goal_bearing_rad.0,
            goal_bearing_rad.1,
            &self.lens,
            &self.perception,
            &mut self.policy,
        );
        self.last_target_px = command.target_px;
        command
    }
}

/// `gt-depth`: the renderer's z-depth at the window's start, obstacle
/// nearer than `Z_f + DoF/2` (the defocus method's in-focus band). The
/// reference trajectory for path-length increase.
pub struct GtDepthSource {
    common: FrameMethod,
    obstacles: GtDepthObstacles,
}

impl GtDepthSource {
    /// A source with the configured camera at f/22 and the default band.
    pub fn new(config: &BlurnavConfig) -> Result<Self, EvalError> {
        let common = FrameMethod::new(config, Method::GtDepth)?;
        let obstacles = GtDepthObstacles::new(&GtDepthConfig::default(), &common.lens)?;
        Ok(Self { common, obstacles })
    }
}

impl MapSource for GtDepthSource {
    fn method(&self) -> Method {
        Method::GtDepth
    }

    fn observe(
        &mut self,
        scene: &Scene,
        motion: &WindowMotion,
        goal_bearing_rad: (f64, f64),
    ) -> Result<Observation, EvalError> {
        let c = &mut self.common;
        let render_us = c.render_depth(scene, &motion.pose)?;
        let started = Instant::now();
        self.obstacles.compute(&c.frame.depth_m, &mut c.mask)?;
        let pixels = c.frame.depth_m.data.len();
        Ok(c.observation(goal_bearing_rad, started, render_us, pixels))
    }

    fn snapshot(&self) -> Snapshot<'_> {
        let c = &self.common;
        Snapshot {
            // (Depth-only renders: no luminance.)
            luminance: None,
            event_frame: None,
            map: Some(&c.frame.depth_m),
            target_px: c.last_target_px,
        }
    }
}

/// `flow`: Horn–Schunck flow between the previous control step's f/22
/// frame and this one, de-rotated with the known body motion between the
/// two poses → inverse depth → obstacle mask → the shared policy.
///
/// When the flow carries no depth information at all (the first step, or
/// a robot at rest: every pixel ambiguous) the mask is left empty and the
/// policy flies the goal bearing, exactly what the event methods do with
/// an empty window; marking the whole view as obstacle would brake a
/// robot at rest forever.
pub struct FlowSource {
    common: FrameMethod,
    previous: Image<f32>,
    /// Pose, window start and window index of `previous`.
    previous_at: Option<(CameraPose, i64, u64)>,
    flow: FlowObstacles,
}

impl FlowSource {
    /// A source with the configured camera at f/22 and the default flow.
    pub fn new(config: &BlurnavConfig) -> Result<Self, EvalError> {
        let common = FrameMethod::new(config, Method::Flow)?;
        let (w, h) = (common.frame.luminance.width, common.frame.luminance.height);
        let flow = FlowObstacles::new(&FlowConfig::default(), &common.lens)?;
        Ok(Self {
            common,
            previous: Image::new(w, h, 0.0),
            previous_at: None,
            flow,
        })
    }

    /// The last step's inverse depth at the flow resolution, 1/m.
    pub fn inverse_depth_per_m(&self) -> &Image<f32> {
        self.flow.inverse_depth_per_m()
    }
}

impl MapSource for FlowSource {
    fn method(&self) -> Method {
        Method::Flow
    }

    fn observe(
        &mut self,
        scene: &Scene,
        motion: &WindowMotion,
        goal_bearing_rad: (f64, f64),
    ) -> Result<Observation, EvalError> {
        let c = &mut self.common;
        let render_us = c.render(scene, &motion.pose)?;
        let started = Instant::now();
        let consecutive = self.previous_at.filter(|&(_, t_us, index)| {
            index + 1 == motion.window_index && t_us < motion.t_start_us
        });
        let mut informative = false;
        if let Some((pose, t_us, _)) = consecutive {
            let dt_s = (motion.t_start_us - t_us) as f64 * 1e-6;
            let body = BodyMotion::from_poses(&pose, &motion.pose, dt_s)?;
            self.flow
                .compute(&self.previous, &c.frame.luminance, &body, dt_s, &mut c.mask)?;
            informative = self
                .flow
                .inverse_depth_per_m()
                .data
                .iter()
                .any(|v| !v.is_nan());
        }
        if !informative {
            let (w, h) = (c.frame.luminance.width, c.frame.luminance.height);
            c.mask.reset(w, h, 0);
        }
        if consecutive.is_none() {
            // Not the next window of one flight (the first step, or a
            // jump): the policy's memory of earlier views does not apply.
            c.policy.reset();
        }
        let pixels = c.frame.luminance.data.len();
        let observation = c.observation(goal_bearing_rad, started, render_us, pixels);
        // Keep this frame for the next step (a swap: no allocation).
        std::mem::swap(&mut self.previous, &mut c.frame.luminance);
        self.previous_at = Some((motion.pose, motion.t_start_us, motion.window_index));
        Ok(observation)
    }

    fn snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            // After the swap the newest frame is `previous`.
            luminance: Some(&self.previous),
            event_frame: None,
            map: Some(self.flow.inverse_depth_per_m()),
            target_px: self.common.last_target_px,
        }
    }
}

/// `onnx-depth` (cargo feature `onnx`): a user-supplied monocular depth
/// network on the f/22 frame at the window's start → inverse depth →
/// obstacle mask → the shared policy. The model and its conventions come
/// from the `[onnx_depth]` section.
#[cfg(feature = "onnx")]
pub struct OnnxDepthSource {
    common: FrameMethod,
    network: blurnav_baselines::OnnxDepth,
}

#[cfg(feature = "onnx")]
impl OnnxDepthSource {
    /// Load the configured model for the configured camera at f/22.
    pub fn new(config: &BlurnavConfig) -> Result<Self, EvalError> {
        let common = FrameMethod::new(config, Method::OnnxDepth)?;
        let network = blurnav_baselines::OnnxDepth::new(&config.onnx_depth, &common.lens)?;
        Ok(Self { common, network })
    }
}

#[cfg(feature = "onnx")]
impl MapSource for OnnxDepthSource {
    fn method(&self) -> Method {
        Method::OnnxDepth
    }

    fn observe(
        &mut self,
        scene: &Scene,
        motion: &WindowMotion,
        goal_bearing_rad: (f64, f64),
    ) -> Result<Observation, EvalError> {
        let c = &mut self.common;
        let render_us = c.render(scene, &motion.pose)?;
        let started = Instant::now();
        self.network.compute(&c.frame.luminance, &mut c.mask)?;
        let pixels = c.frame.luminance.data.len();
        Ok(c.observation(goal_bearing_rad, started, render_us, pixels))
    }

    fn snapshot(&self) -> Snapshot<'_> {
        let c = &self.common;
        Snapshot {
            luminance: Some(&c.frame.luminance),
            event_frame: None,
            map: Some(self.network.inverse_depth()),
            target_px: c.last_target_px,
        }
    }
}

#[cfg(test)]
mod tests {
    use blurnav_core::DVec3;
    use blurnav_scene::Trunk;

    use super::*;

    fn small() -> BlurnavConfig {
        let mut c = BlurnavConfig::default();
        c.camera.width_px = 64;
        c.camera.height_px = 48;
        // The default sensor cropped (same 56.25 µm pixels, so the same
        // in-focus band as at 640×480).
        c.camera.sensor_width_m = 64.0 * 56.25e-6;
        c
    }

    fn motion(x_m: f64, index: u64, speed_mps: f64) -> WindowMotion {
        WindowMotion {
            pose: CameraPose::level(DVec3::new(x_m, 5.0, 1.0), 0.0),
            velocity_mps: DVec3::new(speed_mps, 0.0, 0.0),
            yaw_rate_rad_s: 0.0,
            t_start_us: index as i64 * 50_000,
            window_us: 1000,
            window_index: index,
        }
    }

    #[test]
    fn gt_depth_steers_around_a_near_trunk_and_ignores_a_far_one() {
        let c = small();
        let mut scene = Scene::empty_room(&c.scene, 1);
        scene.trunks.push(Trunk::new([3.2, 5.0], 0.2)); // surface 1.0 m ahead
        let mut gt = GtDepthSource::new(&c).unwrap();
        let obs = gt
            .observe(&scene, &motion(2.0, 0, 0.0), (0.0, 0.0))
            .unwrap();
        assert_eq!(obs.events_in_window, 64 * 48);
        assert!(
            obs.command.blocked || obs.command.target_yaw_rad.abs() > 0.1,
            "{:?}",
            obs.command
        );
        // From 2.5 m away the same trunk is beyond the band: fly at the goal
        // (a fresh source: the policy's occupancy memory belongs to one
        // continuous flight, not to a teleport).
        let mut gt = GtDepthSource::new(&c).unwrap();
        let far = gt
            .observe(&scene, &motion(0.5, 2, 0.0), (0.05, 0.0))
            .unwrap();
        assert!(!far.command.blocked);
        assert!(
            (far.command.target_yaw_rad - 0.05).abs() < 1e-9,
            "{:?}",
            far.command
        );
    }

    #[test]
    fn flow_without_parallax_flies_the_goal_bearing_then_sees_a_near_trunk() {
        // 160×120 on the full sensor: the flow runs at 40×30.
        let mut c = BlurnavConfig::default();
        c.camera.width_px = 160;
        c.camera.height_px = 120;
        let mut scene = Scene::empty_room(&c.scene, 1);
        // Surface ~1.1 m away, 0.32 rad left of the heading.
        scene.trunks.push(Trunk::new([3.3, 5.4], 0.2));
        let mut flow = FlowSource::new(&c).unwrap();
        // First step: no previous frame, no information.
        let first = flow
            .observe(&scene, &motion(2.0, 0, 1.5), (0.1, 0.0))
            .unwrap();
        assert!(!first.command.blocked);
        assert!((first.command.target_yaw_rad - 0.1).abs() < 1e-9);
        // Next step, 7.5 cm further: the near trunk shows parallax.
        let next = flow
            .observe(&scene, &motion(2.075, 1, 1.5), (0.1, 0.0))
            .unwrap();
        let inv = flow.inverse_depth_per_m();
        let limit_m = GtDepthObstacles::new(&GtDepthConfig::default(), &c.camera)
            .unwrap()
            .near_limit_m();
        let near = inv
            .data
            .iter()
            .filter(|v| f64::from(**v) > 1.0 / limit_m)
            .count();
        assert!(near > 0, "no near flow pixels");
        assert!(next.command.target_yaw_rad.is_finite());
        // A skipped window index is not consecutive: back to no information.
        let skip = flow
            .observe(&scene, &motion(2.3, 5, 1.5), (0.1, 0.0))
            .unwrap();
        assert!((skip.command.target_yaw_rad - 0.1).abs() < 1e-9);
    }
    /// The tiny committed test network (inverse depth = 1 / (luminance +
    /// 0.1), 32×24 input: dark reads as near) flown through the closed
    /// loop: the plumbing from render to network to policy to flight.
    #[cfg(feature = "onnx")]
    #[test]
    fn onnx_depth_flies_the_closed_loop_with_the_test_model() {
        use crate::trial::{TrialSpec, run_trial};
        let mut c = small();
        c.onnx_depth = blurnav_baselines::OnnxDepthConfig {
            model_path: concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../blurnav-baselines/testdata/tiny_inverse_luminance_nchw.onnx"
            )
            .into(),
            input_width_px: 32,
            input_height_px: 24,
            srgb_encode: false,
            mean: [0.0; 3],
            std: [1.0; 3],
            top_fraction: 0.2,
            ..blurnav_baselines::OnnxDepthConfig::default()
        };
        c.trial.time_limit_s = 1.0;
        let scene = Scene::empty_room(&c.scene, 1);
        // One observation: the map is the network's inverse depth at the
        // camera resolution, its mask the top 20 %.
        let mut source = OnnxDepthSource::new(&c).unwrap();
        let obs = source
            .observe(&scene, &motion(2.0, 0, 1.5), (0.0, 0.0))
            .unwrap();
        assert_eq!(obs.events_in_window, 64 * 48);
        assert!(obs.command.target_yaw_rad.is_finite());
        let snap = source.snapshot();
        let map = snap.map.unwrap();
        let lum = snap.luminance.unwrap();
        assert_eq!((map.width, map.height), (64, 48));
        // Darker pixels read nearer: the mean inverse depth of the darker
        // half of the pixels exceeds that of the brighter half.
        let mut order: Vec<usize> = (0..lum.data.len()).collect();
        order.sort_by(|&i, &j| lum.data[i].total_cmp(&lum.data[j]));
        let half = order.len() / 2;
        let mean = |ix: &[usize]| {
            ix.iter().map(|&i| f64::from(map.data[i])).sum::<f64>() / ix.len() as f64
        };
        let (near, far) = (mean(&order[..half]), mean(&order[half..]));
        assert!(
            near.is_finite() && far.is_finite() && near > far,
            "{near} vs {far}"
        );
        // A short flight through the empty room runs end to end, the same
        // way twice.
        let spec = TrialSpec {
            scene,
            start_xy_m: [2.0, 5.0],
            goal_xy_m: [8.0, 5.0],
            start_yaw_rad: None,
            seed: 3,
        };
        let a = run_trial(&c, Method::OnnxDepth, &spec, &mut |_| Ok(())).unwrap();
        let b = run_trial(&c, Method::OnnxDepth, &spec, &mut |_| Ok(())).unwrap();
        assert!(a.steps >= 19, "{}", a.steps);
        assert_eq!(a.records.len(), b.records.len());
        for (x, y) in a.records.iter().zip(&b.records) {
            assert_eq!((x.position_m, &x.command), (y.position_m, &y.command));
        }
    }
}
