//! Flying a control period through a scene: physics steps, collision and
//! goal checks at every step.

use blurnav_core::DVec3;
use blurnav_scene::{Obstacle, Scene};

use crate::NavError;
use crate::model::{Quadrotor, Setpoint};

/// The robot's sphere touched something.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collision {
    /// What was hit.
    pub obstacle: Obstacle,
    /// Robot centre at the first physics step in contact, world metres.
    pub position_m: DVec3,
    /// Simulated time of that step, seconds.
    pub time_s: f64,
}

/// A horizontal goal disc: reached when the robot centre's horizontal
/// distance to `center_xy_m` is at most `radius_m` (altitude is held, so
/// the vertical offset is not part of the criterion).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalRegion {
    /// Goal centre, world x and y in metres.
    pub center_xy_m: [f64; 2],
    /// Radius, metres.
    pub radius_m: f64,
}

impl GoalRegion {
    /// Horizontal distance from `p` to the goal centre, metres.
    pub fn distance_m(&self, p: DVec3) -> f64 {
        let [x, y] = self.center_xy_m;
        (p.x - x).hypot(p.y - y)
    }

    /// True when `p` is inside the region.
    pub fn contains(&self, p: DVec3) -> bool {
        self.distance_m(p) <= self.radius_m
    }
}

/// How a flown segment ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SegmentEnd {
    /// Flew the whole duration without touching anything or arriving.
    Elapsed,
    /// Entered the goal region.
    ReachedGoal,
    /// Touched an obstacle; the vehicle stops there.
    Collided(Collision),
}

/// The robot's sphere of `radius_m` at `position_m` against the scene.
pub fn check_collision(
    scene: &Scene,
    position_m: DVec3,
    radius_m: f64,
    time_s: f64,
) -> Option<Collision> {
    scene
        .collision(position_m, radius_m)
        .map(|obstacle| Collision {
            obstacle,
            position_m,
            time_s,
        })
}

/// Fly `quad` under `setpoint` for `duration_s` seconds (rounded to whole
/// physics steps, at least one), checking after every step for a collision
/// of the sphere of `radius_m`, then for the goal. Adds the distance flown
/// to `path_length_m`. At 3 m/s and 2 ms steps the robot moves 6 mm per
/// step, so per-step checks cannot tunnel through a trunk.
pub fn fly_segment(
    quad: &mut Quadrotor,
    setpoint: &Setpoint,
    duration_s: f64,
    scene: &Scene,
    radius_m: f64,
    goal: &GoalRegion,
    path_length_m: &mut f64,
) -> Result<SegmentEnd, NavError> {
    let dt = quad.config().physics_step_s;
    let steps = ((duration_s / dt).round() as usize).max(1);
    for _ in 0..steps {
        let before = quad.state().position_m;
        quad.step(setpoint)?;
        let s = quad.state();
        *path_length_m += (s.position_m - before).length();
        if let Some(c) = check_collision(scene, s.position_m, radius_m, s.time_s) {
            return Ok(SegmentEnd::Collided(c));
        }
        if goal.contains(s.position_m) {
            return Ok(SegmentEnd::ReachedGoal);
        }
    }
    Ok(SegmentEnd::Elapsed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DroneState, FlightConfig};
    use blurnav_scene::{ForestParams, Trunk};

    fn room_with_trunk() -> Scene {
        let params = ForestParams {
            ceiling_height_m: Some(3.0),
            ..ForestParams::default()
        };
        let mut scene = Scene::empty_room(&params, 7);
        scene.trunks.push(Trunk::new([5.0, 5.0], 0.2));
        scene
    }

    #[test]
    fn collision_distances_are_exact() {
        let scene = room_with_trunk();
        let r = 0.25;
        let reach = 0.2 + r;
        let eps = 1e-9;
        for angle in [0.0f64, 1.0, 2.5, -2.0] {
            let dir = DVec3::new(angle.cos(), angle.sin(), 0.0);
            let c = DVec3::new(5.0, 5.0, 1.0);
            assert_eq!(
                check_collision(&scene, c + dir * (reach + eps), r, 0.0),
                None
            );
            let hit = check_collision(&scene, c + dir * (reach - eps), r, 1.5).unwrap();
            assert_eq!(hit.obstacle, Obstacle::Trunk(0));
            assert_eq!(hit.time_s, 1.5);
        }
        // Walls at x = 0 and y = max, ceiling, floor.
        let [_, ymax] = scene.room.max_xy_m;
        let at = |x: f64, y: f64, z: f64| check_collision(&scene, DVec3::new(x, y, z), r, 0.0);
        assert_eq!(at(r + eps, 2.0, 1.0), None);
        assert_eq!(at(r - eps, 2.0, 1.0).unwrap().obstacle, Obstacle::Wall);
        assert_eq!(at(2.0, ymax - r - eps, 1.0), None);
        assert_eq!(
            at(2.0, ymax - r + eps, 1.0).unwrap().obstacle,
            Obstacle::Wall
        );
        assert_eq!(at(2.0, 2.0, 3.0 - r - eps), None);
        assert_eq!(
            at(2.0, 2.0, 3.0 - r + eps).unwrap().obstacle,
            Obstacle::Ceiling
        );
        let floor = scene.floor_height_m(2.0, 2.0);
        assert_eq!(at(2.0, 2.0, floor + r + eps), None);
        assert_eq!(
            at(2.0, 2.0, floor + r - eps).unwrap().obstacle,
            Obstacle::Floor
        );
    }

    #[test]
    fn flying_into_a_trunk_stops_at_first_contact() {
        let scene = room_with_trunk();
        let config = FlightConfig::default();
        let r = 0.25;
        let mut quad =
            Quadrotor::new(&config, DroneState::at_rest(DVec3::new(2.0, 5.0, 1.0), 0.0)).unwrap();
        let sp = Setpoint {
            velocity_world_mps: DVec3::new(2.0, 0.0, 0.0),
            ..Setpoint::hover(1.0)
        };
        let goal = GoalRegion {
            center_xy_m: [9.0, 5.0],
            radius_m: 0.5,
        };
        let mut path = 0.0;
        let end = fly_segment(&mut quad, &sp, 10.0, &scene, r, &goal, &mut path).unwrap();
        let SegmentEnd::Collided(c) = end else {
            panic!("expected a collision, got {end:?}")
        };
        assert_eq!(c.obstacle, Obstacle::Trunk(0));
        let d = (c.position_m.truncate() - glam::DVec2::new(5.0, 5.0)).length();
        let step_m = config.max_speed_mps * config.physics_step_s;
        assert!(d < 0.45 && d > 0.45 - step_m, "contact distance {d}");
        assert!((path - (c.position_m.x - 2.0)).abs() < 0.01, "path {path}");
        // Beside the trunk (clearance 0.1 m) the same flight reaches the goal.
        let mut quad = Quadrotor::new(
            &config,
            DroneState::at_rest(DVec3::new(2.0, 5.55, 1.0), 0.0),
        )
        .unwrap();
        let goal = GoalRegion {
            center_xy_m: [9.0, 5.55],
            radius_m: 0.5,
        };
        let end = fly_segment(&mut quad, &sp, 10.0, &scene, r, &goal, &mut path).unwrap();
        assert_eq!(end, SegmentEnd::ReachedGoal);
        assert!(goal.contains(quad.state().position_m));
    }
}
