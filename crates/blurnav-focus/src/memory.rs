//! The policy's memory of obstacles it has seen, carried with the robot's
//! own motion.
//!
//! At f/1.6 "sharp" means "near the focus distance": a blocked run of the
//! obstacle mask is an obstacle between the run's edge bearings at a depth
//! in the focus band, `depth_frac`·Z_f (paper §2.1: the in-focus band's
//! metric range is the cue; no depth is computed). The memory keeps that
//! wedge in the robot's frame and moves it with the robot's odometry
//! ([`EgoMotion`]), so an obstacle keeps blocking its bearings when it
//! blurs again inside Z_f (a trunk nearer than the band reads as free
//! space in one window) or leaves the field of view beside the robot,
//! until the robot has passed it. A run that overlaps a remembered
//! wedge's bearings is the same obstacle seen again and replaces it, so
//! each obstacle is remembered once, as last seen.

use serde::{Deserialize, Serialize};

/// The robot's own motion since the previous window, in the previous
/// window's body frame (x forward, y left): what odometry gives a robot.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EgoMotion {
    /// Displacement forward, m.
    pub forward_m: f64,
    /// Displacement left, m.
    pub left_m: f64,
    /// Heading change, rad (+ = left).
    pub yaw_rad: f64,
}

impl EgoMotion {
    /// The motion from pose `(x, y, yaw)` to pose `(x', y', yaw')`, both
    /// in one world frame (metres, radians), expressed in the first pose's
    /// body frame.
    pub fn between(from: [f64; 3], to: [f64; 3]) -> Self {
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        let (s, c) = from[2].sin_cos();
        let dyaw = (to[2] - from[2] + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        Self {
            forward_m: c * dx + s * dy,
            left_m: -s * dx + c * dy,
            yaw_rad: dyaw,
        }
    }

    /// `p` (body frame before the motion) in the body frame after it.
    fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw_rad.sin_cos();
        let (x, y) = (p[0] - self.forward_m, p[1] - self.left_m);
        [c * x + s * y, -s * x + c * y]
    }
}

/// Points per remembered edge ray (near to far).
const EDGE_POINTS: usize = 4;

/// Most obstacles the memory holds; the one unseen longest goes first.
pub const MEMORY_CAPACITY: usize = 32;

/// A run within this of a remembered wedge's bearings is that obstacle
/// seen again, rad (about two mask columns at the default lens).
const SAME_OBSTACLE_RAD: f64 = 0.05;

/// One remembered obstacle: its left and right edge rays from near to far
/// depth, body frame, and the windows since it was last seen.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Wedge {
    left: [[f64; 2]; EDGE_POINTS],
    right: [[f64; 2]; EDGE_POINTS],
    age: u32,
}

impl Wedge {
    /// The wedge between bearings `left_yaw ≥ right_yaw` from depth
    /// `near` to `far`.
    fn new(left_yaw: f64, right_yaw: f64, near: f64, far: f64) -> Self {
        let ray = |yaw: f64| {
            let t = yaw.tan();
            std::array::from_fn(|k| {
                let z = near + (far - near) * k as f64 / (EDGE_POINTS - 1) as f64;
                [z, z * t]
            })
        };
        Self {
            left: ray(left_yaw),
            right: ray(right_yaw),
            age: 0,
        }
    }

    /// Points not yet behind the robot's back (`x > −clear`).
    fn ahead(&self, clear: f64) -> impl Iterator<Item = &[f64; 2]> {
        self.left
            .iter()
            .chain(&self.right)
            .filter(move |p| p[0] > -clear)
    }

    /// Bearings the wedge's points ahead span, rad (clamped to ±π/2).
    fn span(&self, clear: f64) -> Option<(f64, f64)> {
        let half_pi = std::f64::consts::FRAC_PI_2;
        self.ahead(clear).fold(None, |acc, p| {
            let b = p[1].atan2(p[0]).clamp(-half_pi, half_pi);
            Some(acc.map_or((b, b), |(lo, hi): (f64, f64)| (lo.min(b), hi.max(b))))
        })
    }

    /// The bearings it forbids: each point ahead widened by the robot's
    /// clearance at its range, `asin(clear/ρ)` (a right angle within the
    /// clearance).
    fn forbidden(&self, clear: f64) -> Option<(f64, f64)> {
        let half_pi = std::f64::consts::FRAC_PI_2;
        self.ahead(clear).fold(None, |acc, p| {
            let rho = p[0].hypot(p[1]);
            let half = if rho <= clear {
                half_pi
            } else {
                (clear / rho).asin()
            };
            let b = p[1].atan2(p[0]).clamp(-half_pi, half_pi);
            let (lo, hi) = (b - half, b + half);
            Some(acc.map_or((lo, hi), |(l, h): (f64, f64)| (l.min(lo), h.max(hi))))
        })
    }
}

/// The remembered obstacles (part of [`PolicyState`](crate::PolicyState)).
#[derive(Debug, Clone, Default)]
pub struct ObstacleMemory {
    wedges: Vec<Wedge>,
    /// Motion since the last window, applied at the next.
    motion: EgoMotion,
}

impl ObstacleMemory {
    /// Empty, with room for [`MEMORY_CAPACITY`] obstacles.
    pub fn new() -> Self {
        Self {
            wedges: Vec::with_capacity(MEMORY_CAPACITY),
            motion: EgoMotion::default(),
        }
    }

    /// Forget everything (a new flight).
    pub fn clear(&mut self) {
        self.wedges.clear();
        self.motion = EgoMotion::default();
    }

    /// Add the robot's motion since the last window; it moves the memory at
    /// the next [`advance`](Self::advance).
    pub fn add_motion(&mut self, motion: EgoMotion) {
        // Compose: the new motion is in the frame reached by the old one.
        let m = self.motion;
        let (s, c) = m.yaw_rad.sin_cos();
        self.motion = EgoMotion {
            forward_m: m.forward_m + c * motion.forward_m - s * motion.left_m,
            left_m: m.left_m + s * motion.forward_m + c * motion.left_m,
            yaw_rad: m.yaw_rad + motion.yaw_rad,
        };
    }

    /// Move every wedge by the motion added since the last call, age it,
    /// and forget those unseen for `max_windows` windows or passed (every
    /// point behind `−clear`).
    pub fn advance(&mut self, max_windows: u32, clear: f64) {
        let m = std::mem::take(&mut self.motion);
        for w in &mut self.wedges {
            for p in w.left.iter_mut().chain(w.right.iter_mut()) {
                *p = m.apply(*p);
            }
            w.age += 1;
        }
        self.wedges
            .retain(|w| w.age < max_windows && w.ahead(clear).next().is_some());
    }

    /// A blocked run seen now between bearings `left_yaw ≥ right_yaw`:
    /// remembered at depths `near..far`, replacing every wedge whose
    /// bearings it overlaps.
    pub fn observe(&mut self, left_yaw: f64, right_yaw: f64, near: f64, far: f64, clear: f64) {
        self.wedges.retain(|w| {
            w.span(clear).is_none_or(|(lo, hi)| {
                hi < right_yaw - SAME_OBSTACLE_RAD || lo > left_yaw + SAME_OBSTACLE_RAD
            })
        });
        if self.wedges.len() >= MEMORY_CAPACITY
            && let Some(oldest) = (0..self.wedges.len()).max_by_key(|&i| self.wedges[i].age)
        {
            self.wedges.swap_remove(oldest);
        }
        self.wedges.push(Wedge::new(left_yaw, right_yaw, near, far));
    }

    /// The bearing intervals `(lo, hi)` the remembered obstacles forbid,
    /// into `out` (cleared first). Only obstacles not seen in the current
    /// window count: one in view is already blocked by the live mask with
    /// the live clearance, and its wedge (widened at the band's near depth,
    /// the worst case of an unknown depth) would forbid more than the live
    /// view in the very window it is seen. The memory stands in for the
    /// view only where the view has lost an obstacle.
    pub fn forbidden_into(&self, clear: f64, out: &mut Vec<(f64, f64)>) {
        out.clear();
        out.extend(
            self.wedges
                .iter()
                .filter(|w| w.age > 0)
                .filter_map(|w| w.forbidden(clear)),
        );
    }

    /// Obstacles remembered.
    pub fn len(&self) -> usize {
        self.wedges.len()
    }

    /// True when nothing is remembered.
    pub fn is_empty(&self) -> bool {
        self.wedges.is_empty()
    }

    /// Each remembered obstacle's left and right edge points (near to far)
    /// in the body frame, for figures and tests.
    pub fn wedges(&self) -> impl Iterator<Item = (&[[f64; 2]], &[[f64; 2]])> {
        self.wedges.iter().map(|w| (&w.left[..], &w.right[..]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ego_motion_between_poses() {
        // Facing +y, moving 1 m along +y and turning left by 0.1.
        let m = EgoMotion::between([2.0, 3.0, std::f64::consts::FRAC_PI_2], [2.0, 4.0, 1.6708]);
        assert!(
            (m.forward_m - 1.0).abs() < 1e-12 && m.left_m.abs() < 1e-12,
            "{m:?}"
        );
        assert!((m.yaw_rad - 0.1).abs() < 1e-4);
        // Sideways: 0.5 m to the robot's right.
        let m = EgoMotion::between([0.0, 0.0, 0.0], [0.0, -0.5, 0.0]);
        assert!((m.left_m + 0.5).abs() < 1e-12 && m.forward_m.abs() < 1e-12);
        // Across ±π.
        let m = EgoMotion::between([0.0, 0.0, 3.1], [0.0, 0.0, -3.1]);
        assert!((m.yaw_rad - (std::f64::consts::TAU - 6.2)).abs() < 1e-12);
    }

    #[test]
    fn a_wedge_moves_with_the_robot_and_is_forgotten_once_passed() {
        let mut mem = ObstacleMemory::new();
        let clear = 0.3;
        // A trunk 0.2 rad wide straight ahead, remembered at 1–2 m.
        mem.observe(0.1, -0.1, 1.0, 2.0, clear);
        let mut f = Vec::new();
        // In view this window: the live mask blocks it, the memory does not.
        mem.forbidden_into(clear, &mut f);
        assert!(f.is_empty(), "{f:?}");
        // Lost from view one window later, without moving: now remembered.
        mem.advance(40, clear);
        mem.forbidden_into(clear, &mut f);
        let (lo, hi) = f[0];
        // Widened by asin(0.3/ρ) at the near end (ρ = 1/cos 0.1).
        let half = (0.3 * 0.1f64.cos()).asin();
        assert!(
            (hi - (0.1 + half)).abs() < 1e-9 && (lo + 0.1 + half).abs() < 1e-9,
            "{f:?}"
        );
        // Fly 0.5 m forward: the near end is at 0.5 m, the wedge forbids more.
        mem.add_motion(EgoMotion {
            forward_m: 0.5,
            ..EgoMotion::default()
        });
        mem.advance(40, clear);
        mem.forbidden_into(clear, &mut f);
        assert!(f[0].1 > hi + 0.2, "{f:?}");
        // Sidestep 1 m left: it is off to the right now.
        mem.add_motion(EgoMotion {
            left_m: 1.0,
            ..EgoMotion::default()
        });
        mem.advance(40, clear);
        mem.forbidden_into(clear, &mut f);
        assert!(f[0].1 < 0.0, "{f:?}");
        // 2 m further forward: all of it behind the robot's back.
        mem.add_motion(EgoMotion {
            forward_m: 2.0,
            ..EgoMotion::default()
        });
        mem.advance(40, clear);
        assert!(mem.is_empty());
    }

    #[test]
    fn seen_again_replaces_and_old_ones_age_out() {
        let mut mem = ObstacleMemory::new();
        mem.observe(0.3, 0.2, 1.0, 2.0, 0.3);
        mem.observe(-0.2, -0.3, 1.0, 2.0, 0.3);
        assert_eq!(mem.len(), 2);
        // Overlaps the first (within the tolerance): replaces it.
        mem.observe(0.19, 0.1, 1.0, 2.0, 0.3);
        assert_eq!(mem.len(), 2);
        for _ in 0..3 {
            mem.advance(3, 0.3);
        }
        assert!(mem.is_empty());
        // Capacity: the oldest goes.
        for k in 0..MEMORY_CAPACITY + 3 {
            mem.advance(1000, 0.3);
            let b = -1.2 + 0.07 * k as f64;
            mem.observe(b + 0.01, b, 1.0, 2.0, 0.3);
        }
        assert_eq!(mem.len(), MEMORY_CAPACITY);
    }

    #[test]
    fn motions_compose_before_they_apply() {
        let mut a = ObstacleMemory::new();
        a.observe(0.05, -0.05, 2.0, 3.0, 0.3);
        let mut b = a.clone();
        let m1 = EgoMotion {
            forward_m: 0.3,
            left_m: 0.1,
            yaw_rad: 0.2,
        };
        let m2 = EgoMotion {
            forward_m: 0.2,
            left_m: -0.1,
            yaw_rad: -0.1,
        };
        a.add_motion(m1);
        a.advance(10, 0.3);
        a.add_motion(m2);
        a.advance(10, 0.3);
        b.add_motion(m1);
        b.add_motion(m2);
        b.advance(10, 0.3);
        let pa: Vec<_> = a
            .wedges()
            .flat_map(|(l, r)| l.iter().chain(r).copied())
            .collect();
        let pb: Vec<_> = b
            .wedges()
            .flat_map(|(l, r)| l.iter().chain(r).copied())
            .collect();
        for (p, q) in pa.iter().zip(&pb) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
        }
    }
}
