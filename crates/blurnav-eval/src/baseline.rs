//! Map sources of the frame-based baselines (`gt-depth`, `flow`): render
//! through the f/22 lens, turn the frame into an obstacle mask with
//! `blurnav-baselines`, and hand the mask to the same policy the event
//! methods use ([`command_from_obstacle_mask`]).

use std::time::Instant;

use blurnav_baselines::{BodyMotion, FlowConfig, FlowObstacles, GtDepthConfig, GtDepthObstacles};
use blurnav_core::{CameraPose, Image, ThinLens};
use blurnav_focus::{PerceptionConfig, PolicyState, command_from_obstacle_mask};
use blurnav_render::{DofMode, Frame, Renderer};
use blurnav_scene::Scene;

use crate::method::{MapSource, Method, Observation, Snapshot, WindowMotion};
use crate::{BlurnavConfig, EvalError};

/// `gt-depth`: the renderer's z-depth at the window's start, obstacle
/// nearer than `Z_f + DoF/2` (the defocus method's in-focus band). The
/// reference trajectory for path-length increase.
pub struct GtDepthSource {
    renderer: Renderer,
    frame: Frame,
    obstacles: GtDepthObstacles,
    mask: Image<u8>,
    lens: ThinLens,
    perception: PerceptionConfig,
    policy: PolicyState,
    last_target_px: Option<[f32; 2]>,
}

impl GtDepthSource {
    /// A source with the configured camera at f/22 and the default band.
    pub fn new(config: &BlurnavConfig) -> Result<Self, EvalError> {
        let lens = config
            .camera
            .with_f_number(Method::GtDepth.f_number(config));
        let mut renderer = Renderer::new(&lens, &config.render)?;
        // Only the depth is read, and depth is the pinhole ray's in every
        // mode: skip the defocus gather.
        renderer.set_dof_mode(DofMode::Pinhole);
        let (w, h) = (lens.width_px as usize, lens.height_px as usize);
        Ok(Self {
            renderer,
            frame: Frame::new(w, h),
            obstacles: GtDepthObstacles::new(&GtDepthConfig::default(), &lens)?,
            mask: Image::new(w, h, 0),
            lens,
            perception: config.perception.clone(),
            policy: PolicyState::with_capacity(w),
            last_target_px: None,
        })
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
        let started = Instant::now();
        self.renderer.render(scene, &motion.pose, &mut self.frame)?;
        let render_us = started.elapsed().as_secs_f64() * 1e6;
        let started = Instant::now();
        self.obstacles
            .compute(&self.frame.depth_m, &mut self.mask)?;
        let command = command_from_obstacle_mask(
            &self.mask,
            goal_bearing_rad.0,
            goal_bearing_rad.1,
            &self.lens,
            &self.perception,
            &mut self.policy,
        );
        let perception_us = started.elapsed().as_secs_f64() * 1e6;
        self.last_target_px = command.target_px;
        Ok(Observation {
            command,
            events_in_window: self.frame.depth_m.data.len(),
            perception_us,
            render_us,
            emulate_us: 0.0,
        })
    }

    fn snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            luminance: Some(&self.frame.luminance),
            event_frame: None,
            map: Some(&self.frame.depth_m),
            target_px: self.last_target_px,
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
    renderer: Renderer,
    frame: Frame,
    previous: Image<f32>,
    /// Pose, window start and window index of `previous`.
    previous_at: Option<(CameraPose, i64, u64)>,
    flow: FlowObstacles,
    mask: Image<u8>,
    lens: ThinLens,
    perception: PerceptionConfig,
    policy: PolicyState,
    last_target_px: Option<[f32; 2]>,
}

impl FlowSource {
    /// A source with the configured camera at f/22 and the default flow.
    pub fn new(config: &BlurnavConfig) -> Result<Self, EvalError> {
        let lens = config.camera.with_f_number(Method::Flow.f_number(config));
        let renderer = Renderer::new(&lens, &config.render)?;
        let (w, h) = (lens.width_px as usize, lens.height_px as usize);
        Ok(Self {
            renderer,
            frame: Frame::new(w, h),
            previous: Image::new(w, h, 0.0),
            previous_at: None,
            flow: FlowObstacles::new(&FlowConfig::default(), &lens)?,
            mask: Image::new(w, h, 0),
            lens,
            perception: config.perception.clone(),
            policy: PolicyState::with_capacity(w),
            last_target_px: None,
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
        let started = Instant::now();
        self.renderer.render(scene, &motion.pose, &mut self.frame)?;
        let render_us = started.elapsed().as_secs_f64() * 1e6;
        let started = Instant::now();
        let consecutive = self.previous_at.filter(|&(_, t_us, index)| {
            index + 1 == motion.window_index && t_us < motion.t_start_us
        });
        let mut informative = false;
        if let Some((pose, t_us, _)) = consecutive {
            let dt_s = (motion.t_start_us - t_us) as f64 * 1e-6;
            let body = BodyMotion::from_poses(&pose, &motion.pose, dt_s)?;
            self.flow.compute(
                &self.previous,
                &self.frame.luminance,
                &body,
                dt_s,
                &mut self.mask,
            )?;
            informative = self
                .flow
                .inverse_depth_per_m()
                .data
                .iter()
                .any(|v| !v.is_nan());
        }
        if !informative {
            self.mask
                .reset(self.frame.luminance.width, self.frame.luminance.height, 0);
        }
        let command = command_from_obstacle_mask(
            &self.mask,
            goal_bearing_rad.0,
            goal_bearing_rad.1,
            &self.lens,
            &self.perception,
            &mut self.policy,
        );
        let perception_us = started.elapsed().as_secs_f64() * 1e6;
        // Keep this frame for the next step (a swap: no allocation).
        std::mem::swap(&mut self.previous, &mut self.frame.luminance);
        self.previous_at = Some((motion.pose, motion.t_start_us, motion.window_index));
        self.last_target_px = command.target_px;
        Ok(Observation {
            command,
            events_in_window: self.previous.data.len(),
            perception_us,
            render_us,
            emulate_us: 0.0,
        })
    }

    fn snapshot(&self) -> Snapshot<'_> {
        Snapshot {
            // After the swap the newest frame is `previous`.
            luminance: Some(&self.previous),
            event_frame: None,
            map: Some(self.flow.inverse_depth_per_m()),
            target_px: self.last_target_px,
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
}
