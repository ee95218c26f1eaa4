use blurnav_core::{CameraPose, DVec3};
use glam::{DMat3, DQuat};

use crate::BaselineError;

/// The robot's motion over one frame interval, in the body frame FLU
/// (x forward, y left, z up) of the *earlier* frame. The camera looks along
/// body +x with image x right and image y down (blurnav-core's convention).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyMotion {
    /// Mean linear velocity over the interval, m/s, body FLU.
    pub velocity_mps: DVec3,
    /// Angular velocity (body rates), rad/s, body FLU, right-hand rule:
    /// `z` > 0 turns left (yaw increases), `y` > 0 pitches the nose down,
    /// `x` > 0 lowers the right side.
    pub angular_velocity_radps: DVec3,
}

/// Body FLU → camera (right, down, forward).
pub(crate) fn body_to_camera(v: DVec3) -> DVec3 {
    DVec3::new(-v.y, -v.z, v.x)
}

impl BodyMotion {
    /// The constant-rate motion that takes the camera from `prev` to `next`
    /// in `dt_s` seconds (the rotation's axis-angle divided by `dt_s`).
    pub fn from_poses(
        prev: &CameraPose,
        next: &CameraPose,
        dt_s: f64,
    ) -> Result<Self, BaselineError> {
        check_dt(dt_s)?;
        let r_prev = prev.body_to_world();
        let world_step = next.position_m - prev.position_m;
        let velocity_mps = r_prev.transpose() * world_step / dt_s;
        let relative = r_prev.transpose() * next.body_to_world();
        let (axis, angle) = DQuat::from_mat3(&relative).normalize().to_axis_angle();
        let motion = Self {
            velocity_mps,
            angular_velocity_radps: axis * (angle / dt_s),
        };
        motion.validate()?;
        Ok(motion)
    }

    /// Every component finite.
    pub fn validate(&self) -> Result<(), BaselineError> {
        for (field, v) in [
            ("velocity_mps", self.velocity_mps),
            ("angular_velocity_radps", self.angular_velocity_radps),
        ] {
            if !v.is_finite() {
                return Err(BaselineError::BadMotion {
                    field,
                    reason: format!("must be finite, got {v}"),
                });
            }
        }
        Ok(())
    }

    /// Rotation of the camera over `dt_s` expressed in the earlier camera
    /// frame: a point with camera coordinates `p` before has `Rᵀ·p` after
    /// (rotation alone).
    pub(crate) fn camera_rotation(&self, dt_s: f64) -> DMat3 {
        let w = body_to_camera(self.angular_velocity_radps);
        let angle = w.length() * dt_s;
        if angle == 0.0 {
            DMat3::IDENTITY
        } else {
            DMat3::from_axis_angle(w.normalize(), angle)
        }
    }
}

pub(crate) fn check_dt(dt_s: f64) -> Result<(), BaselineError> {
    if dt_s.is_finite() && dt_s > 0.0 {
        Ok(())
    } else {
        Err(BaselineError::BadMotion {
            field: "dt_s",
            reason: format!("must be a finite number of seconds > 0, got {dt_s}"),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn from_poses_recovers_rates_and_velocity() {
        let prev = CameraPose::level(DVec3::new(1.0, 2.0, 1.5), 0.5);
        let dt = 0.05;
        // 1 m/s along the heading, turning left at 0.8 rad/s.
        let fwd = DVec3::new(0.5f64.cos(), 0.5f64.sin(), 0.0);
        let next = CameraPose::level(prev.position_m + fwd * dt, 0.5 + 0.8 * dt);
        let m = BodyMotion::from_poses(&prev, &next, dt).unwrap();
        assert!(
            (m.velocity_mps - DVec3::X).length() < 1e-9,
            "{:?}",
            m.velocity_mps
        );
        assert!((m.angular_velocity_radps - DVec3::new(0.0, 0.0, 0.8)).length() < 1e-9);
        // Nose up = negative body-y rate.
        let up = CameraPose {
            pitch_rad: 0.01,
            ..prev
        };
        let m = BodyMotion::from_poses(&prev, &up, dt).unwrap();
        assert!((m.angular_velocity_radps - DVec3::new(0.0, -0.2, 0.0)).length() < 1e-9);
        assert!(BodyMotion::from_poses(&prev, &next, 0.0).is_err());
    }

    #[test]
    fn camera_rotation_moves_points_as_the_pose_does() {
        // Turning left, a point straight ahead ends up to the right.
        let m = BodyMotion {
            angular_velocity_radps: DVec3::new(0.0, 0.0, 1.0),
            ..BodyMotion::default()
        };
        let r = m.camera_rotation(0.1);
        let after = r.transpose() * DVec3::new(0.0, 0.0, 1.0);
        assert!(after.x > 0.09 && after.x < 0.1, "{after}");
        let prev = CameraPose::level(DVec3::ZERO, 0.0);
        let next = CameraPose::level(DVec3::ZERO, 0.1);
        let world = DVec3::new(3.0, 0.0, 0.0);
        let via_pose = next.world_to_camera(world);
        let via_rot = r.transpose() * prev.world_to_camera(world);
        assert!(
            (via_pose - via_rot).length() < 1e-12,
            "{via_pose} vs {via_rot}"
        );
    }
}
