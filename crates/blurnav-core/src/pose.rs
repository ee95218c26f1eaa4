use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// Where a camera (or the robot body) is and where it looks.
///
/// World frame: metres, right-handed, `z` up; the floor is near `z = 0`.
/// Body frame FLU (x forward, y left, z up). Orientation is
/// `R = Rz(yaw) · Ry(−pitch) · Rx(roll)`: yaw 0 looks along +x and positive
/// yaw turns left (towards +y); positive pitch is nose up; positive roll
/// lowers the right side. The camera looks along body +x with image x to the
/// right and image y down.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraPose {
    /// Position of the optical centre, world metres.
    pub position_m: DVec3,
    /// Heading, radians.
    pub yaw_rad: f64,
    /// Nose-up angle, radians.
    pub pitch_rad: f64,
    /// Right-side-down angle, radians.
    pub roll_rad: f64,
}

impl CameraPose {
    /// A level pose at `position_m` with heading `yaw_rad`.
    pub fn level(position_m: DVec3, yaw_rad: f64) -> Self {
        Self {
            position_m,
            yaw_rad,
            pitch_rad: 0.0,
            roll_rad: 0.0,
        }
    }

    /// Body-to-world rotation (columns: body forward, left, up in world).
    pub fn body_to_world(&self) -> DMat3 {
        DMat3::from_rotation_z(self.yaw_rad)
            * DMat3::from_rotation_y(-self.pitch_rad)
            * DMat3::from_rotation_x(self.roll_rad)
    }

    /// Camera axes in world coordinates: `(right, down, forward)`.
    pub fn camera_axes(&self) -> (DVec3, DVec3, DVec3) {
        let r = self.body_to_world();
        (-r.y_axis, -r.z_axis, r.x_axis)
    }

    /// A world point in camera coordinates (right, down, forward).
    pub fn world_to_camera(&self, p: DVec3) -> DVec3 {
        let (right, down, forward) = self.camera_axes();
        let d = p - self.position_m;
        DVec3::new(d.dot(right), d.dot(down), d.dot(forward))
    }

    /// A camera-frame direction (right, down, forward) in world coordinates.
    pub fn camera_to_world_dir(&self, c: DVec3) -> DVec3 {
        let (right, down, forward) = self.camera_axes();
        right * c.x + down * c.y + forward * c.z
    }

    /// True when roll and pitch are zero, so every image column maps to one
    /// vertical plane in the world (renderers use this to cast one 2-D ray
    /// per column).
    pub fn is_level(&self) -> bool {
        self.pitch_rad == 0.0 && self.roll_rad == 0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_follow_convention() {
        let p = CameraPose::level(DVec3::ZERO, 0.0);
        let (r, d, f) = p.camera_axes();
        assert!((f - DVec3::X).length() < 1e-12);
        assert!((r + DVec3::Y).length() < 1e-12);
        assert!((d + DVec3::Z).length() < 1e-12);
        let p = CameraPose::level(DVec3::ZERO, std::f64::consts::FRAC_PI_2);
        assert!((p.camera_axes().2 - DVec3::Y).length() < 1e-12);
        let up = CameraPose {
            pitch_rad: 0.3,
            ..CameraPose::default()
        };
        assert!(up.camera_axes().2.z > 0.0);
        let rolled = CameraPose {
            roll_rad: 0.3,
            ..CameraPose::default()
        };
        assert!(rolled.camera_axes().0.z < 0.0, "right side goes down");
        let c = p.world_to_camera(DVec3::new(0.0, 2.0, 0.5));
        assert!((c - DVec3::new(0.0, -0.5, 2.0)).length() < 1e-12);
    }
}
