//! Quadrotor point mass with attitude limits, drag, and a velocity PID.

use blurnav_core::{CameraPose, DVec3};

use crate::NavError;
use crate::config::{FlightConfig, GRAVITY_MPS2, PidGains, YawMode};

/// What the controller is asked to do until the next setpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Desired velocity in the world frame, m/s. Its `z` is ignored while
    /// altitude hold is on.
    pub velocity_world_mps: DVec3,
    /// Heading of the goal, radians; used by [`YawMode::Goal`].
    pub goal_yaw_rad: Option<f64>,
    /// Heading of the perception's target, radians; used by
    /// [`YawMode::Target`].
    pub target_yaw_rad: Option<f64>,
    /// Altitude to hold, metres; `None` flies `velocity_world_mps.z`.
    pub hold_altitude_m: Option<f64>,
}

impl Setpoint {
    /// Hover in place at `altitude_m`.
    pub fn hover(altitude_m: f64) -> Self {
        Self {
            velocity_world_mps: DVec3::ZERO,
            goal_yaw_rad: None,
            target_yaw_rad: None,
            hold_altitude_m: Some(altitude_m),
        }
    }
}

/// A body-frame velocity (FLU: forward, left, up) as a world velocity for a
/// level vehicle with heading `yaw_rad`.
pub fn body_flu_to_world(velocity_body_mps: [f64; 3], yaw_rad: f64) -> DVec3 {
    let [f, l, u] = velocity_body_mps;
    let (s, c) = yaw_rad.sin_cos();
    DVec3::new(c * f - s * l, s * f + c * l, u)
}

/// Wrap an angle to (−π, π].
pub fn wrap_angle_rad(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    let w = a.rem_euclid(tau);
    if w > std::f64::consts::PI { w - tau } else { w }
}

/// The vehicle's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneState {
    /// Simulated time since the start, seconds.
    pub time_s: f64,
    /// Centre of the robot (and the camera's optical centre), world metres.
    pub position_m: DVec3,
    /// World velocity, m/s.
    pub velocity_mps: DVec3,
    /// Acceleration the thrust currently produces (after the attitude lag,
    /// before drag and gravity compensation), world m/s².
    pub thrust_accel_mps2: DVec3,
    /// Heading, radians, in (−π, π].
    pub yaw_rad: f64,
    /// Current yaw rate, rad/s.
    pub yaw_rate_rad_s: f64,
}

impl DroneState {
    /// At rest at `position_m`, heading `yaw_rad`, time 0.
    pub fn at_rest(position_m: DVec3, yaw_rad: f64) -> Self {
        Self {
            time_s: 0.0,
            position_m,
            velocity_mps: DVec3::ZERO,
            thrust_accel_mps2: DVec3::ZERO,
            yaw_rad: wrap_angle_rad(yaw_rad),
            yaw_rate_rad_s: 0.0,
        }
    }

    /// Body tilt implied by the horizontal thrust acceleration:
    /// `(pitch_rad, roll_rad)`, nose-down pitch negative when accelerating
    /// forward (the body convention of [`CameraPose`]).
    pub fn tilt_rad(&self) -> (f64, f64) {
        let (s, c) = self.yaw_rad.sin_cos();
        let a = self.thrust_accel_mps2;
        let forward = c * a.x + s * a.y;
        let left = -s * a.x + c * a.y;
        let g = GRAVITY_MPS2 + a.z;
        (-(forward / g).atan(), -(left / g).atan())
    }

    /// The camera pose: at the robot centre, heading = yaw, level (the
    /// camera is assumed gimbal-stabilised in roll and pitch, as the
    /// renderer's fast path and the level-flight policy assume).
    pub fn camera_pose(&self) -> CameraPose {
        CameraPose::level(self.position_m, self.yaw_rad)
    }

    /// Horizontal speed, m/s.
    pub fn horizontal_speed_mps(&self) -> f64 {
        self.velocity_mps.truncate().length()
    }
}

/// Per-axis PID on the velocity error in the world frame. The derivative
/// acts on the measured velocity, not on the error, so a setpoint step
/// gives no derivative kick.
#[derive(Debug, Clone, PartialEq)]
pub struct VelocityPid {
    gains: PidGains,
    integral_m: DVec3,
    prev_velocity_mps: Option<DVec3>,
}

impl VelocityPid {
    /// A PID at rest.
    pub fn new(gains: &PidGains) -> Self {
        Self {
            gains: gains.clone(),
            integral_m: DVec3::ZERO,
            prev_velocity_mps: None,
        }
    }

    /// Forget the integral and the derivative history.
    pub fn reset(&mut self) {
        self.integral_m = DVec3::ZERO;
        self.prev_velocity_mps = None;
    }

    /// Commanded acceleration (m/s²) for the desired and measured
    /// velocity, one step of `dt_s` seconds.
    pub fn update(&mut self, desired_mps: DVec3, measured_mps: DVec3, dt_s: f64) -> DVec3 {
        let g = &self.gains;
        let error = desired_mps - measured_mps;
        // Integral separation: integrate only near the setpoint, so a large
        // step (handled by kp and the feed-forward) stores no overshoot.
        let near = error.abs().cmple(DVec3::splat(g.integral_band_mps));
        self.integral_m += DVec3::select(near, error * dt_s, DVec3::ZERO);
        // Anti-windup: bound the integral term's contribution.
        if g.ki_per_s2 > 0.0 {
            let bound = g.integral_limit_mps2 / g.ki_per_s2;
            self.integral_m = self
                .integral_m
                .clamp(DVec3::splat(-bound), DVec3::splat(bound));
        }
        let rate = match self.prev_velocity_mps {
            Some(prev) if dt_s > 0.0 => -(measured_mps - prev) / dt_s,
            _ => DVec3::ZERO,
        };
        self.prev_velocity_mps = Some(measured_mps);
        error * g.kp_per_s + self.integral_m * g.ki_per_s2 + rate * g.kd
    }
}

/// The quadrotor: state, controller and limits. One [`Quadrotor::step`] is
/// one physics step; it allocates nothing.
#[derive(Debug, Clone)]
pub struct Quadrotor {
    config: FlightConfig,
    state: DroneState,
    pid: VelocityPid,
}

impl Quadrotor {
    /// A vehicle in `state`, flown with `config` (validated here).
    pub fn new(config: &FlightConfig, state: DroneState) -> Result<Self, NavError> {
        config.validate().map_err(|e| e.within("flight"))?;
        check_vec("initial position", state.position_m)?;
        check_vec("initial velocity", state.velocity_mps)?;
        Ok(Self {
            config: config.clone(),
            state,
            pid: VelocityPid::new(&config.velocity_pid),
        })
    }

    /// The current state.
    pub fn state(&self) -> &DroneState {
        &self.state
    }

    /// The configuration in use.
    pub fn config(&self) -> &FlightConfig {
        &self.config
    }

    /// Drag acceleration at velocity `v`, m/s² (opposes `v`).
    pub fn drag_accel_mps2(&self, v: DVec3) -> DVec3 {
        -(v * self.config.drag_linear_per_s + v * (v.length() * self.config.drag_quadratic_per_m))
    }

    /// The velocity the controller actually aims for: altitude hold applied,
    /// then clipped to the speed limit.
    pub fn shaped_velocity_mps(&self, setpoint: &Setpoint) -> DVec3 {
        let c = &self.config;
        let mut v = setpoint.velocity_world_mps;
        if let Some(alt) = setpoint.hold_altitude_m {
            v.z = (c.altitude_gain_per_s * (alt - self.state.position_m.z))
                .clamp(-c.max_vertical_speed_mps, c.max_vertical_speed_mps);
        }
        let speed = v.length();
        if speed > c.max_speed_mps {
            v *= c.max_speed_mps / speed;
        }
        v
    }

    /// One physics step of `config.physics_step_s` under `setpoint`.
    pub fn step(&mut self, setpoint: &Setpoint) -> Result<(), NavError> {
        check_vec("velocity setpoint", setpoint.velocity_world_mps)?;
        let dt = self.config.physics_step_s;
        let v_des = self.shaped_velocity_mps(setpoint);
        // Feed-forward the drag at the desired velocity; the PID removes the rest.
        let feed_forward = -self.drag_accel_mps2(v_des);
        let integral_before = self.pid.integral_m;
        let a_cmd = feed_forward + self.pid.update(v_des, self.state.velocity_mps, dt);
        if self.saturates(a_cmd) {
            // Conditional integration (anti-windup): while the thrust is at
            // its limit the integral would only store overshoot.
            self.pid.integral_m = integral_before;
        }
        self.integrate(a_cmd, dt);
        self.turn(setpoint, v_des, dt);
        Ok(())
    }

    /// One physics step with a commanded thrust acceleration instead of the
    /// PID (the limits, attitude lag and drag still apply); heading kept.
    pub fn step_open_loop(&mut self, accel_cmd_mps2: DVec3) -> Result<(), NavError> {
        check_vec("acceleration command", accel_cmd_mps2)?;
        self.integrate(accel_cmd_mps2, self.config.physics_step_s);
        Ok(())
    }

    fn saturates(&self, a_cmd: DVec3) -> bool {
        let c = &self.config;
        a_cmd.truncate().length() > c.max_horizontal_accel_mps2()
            || a_cmd.z.abs() > c.max_vertical_accel_mps2
    }

    fn integrate(&mut self, a_cmd: DVec3, dt: f64) {
        let c = &self.config;
        // Attitude limits: horizontal thrust bounded by the tilt, vertical
        // by the motors' margin.
        let a_h_max = c.max_horizontal_accel_mps2();
        let mut h = a_cmd.truncate();
        let h_len = h.length();
        if h_len > a_h_max {
            h *= a_h_max / h_len;
        }
        let z = a_cmd
            .z
            .clamp(-c.max_vertical_accel_mps2, c.max_vertical_accel_mps2);
        let limited = h.extend(z);
        // First-order attitude response (exact discretisation of the lag).
        let alpha = 1.0 - (-dt / c.attitude_time_constant_s).exp();
        let s = &mut self.state;
        s.thrust_accel_mps2 += (limited - s.thrust_accel_mps2) * alpha;
        let drag = -(s.velocity_mps * c.drag_linear_per_s
            + s.velocity_mps * (s.velocity_mps.length() * c.drag_quadratic_per_m));
        // Semi-implicit Euler: velocity first, then position with the new velocity.
        s.velocity_mps += (s.thrust_accel_mps2 + drag) * dt;
        let speed = s.velocity_mps.length();
        if speed > c.max_speed_mps {
            // The flight controller's speed governor.
            s.velocity_mps *= c.max_speed_mps / speed;
        }
        s.position_m += s.velocity_mps * dt;
        s.time_s += dt;
    }

    fn turn(&mut self, setpoint: &Setpoint, v_des: DVec3, dt: f64) {
        let c = &self.config;
        let s = &mut self.state;
        let desired = match c.yaw_mode {
            YawMode::Fixed => None,
            YawMode::Goal => setpoint.goal_yaw_rad,
            YawMode::Target => setpoint.target_yaw_rad,
            YawMode::Velocity => {
                // Below a crawl the direction is noise: hold the heading.
                (v_des.truncate().length() > 0.05).then(|| v_des.y.atan2(v_des.x))
            }
        };
        let desired = match (c.yaw_mode, desired, setpoint.goal_yaw_rad) {
            (YawMode::Velocity | YawMode::Target, Some(d), Some(g)) if g.is_finite() => {
                let m = c.max_yaw_from_goal_rad;
                Some(g + wrap_angle_rad(d - g).clamp(-m, m))
            }
            _ => desired,
        };
        s.yaw_rate_rad_s = match desired {
            Some(d) if d.is_finite() => (c.yaw_gain_per_s * wrap_angle_rad(d - s.yaw_rad))
                .clamp(-c.max_yaw_rate_rad_s, c.max_yaw_rate_rad_s),
            _ => 0.0,
        };
        s.yaw_rad = wrap_angle_rad(s.yaw_rad + s.yaw_rate_rad_s * dt);
    }
}

fn check_vec(what: &'static str, v: DVec3) -> Result<(), NavError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(NavError::NonFinite {
            what,
            value: [v.x, v.y, v.z],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(config: &FlightConfig) -> Quadrotor {
        Quadrotor::new(config, DroneState::at_rest(DVec3::new(0.0, 0.0, 1.0), 0.0)).unwrap()
    }

    fn run(q: &mut Quadrotor, sp: &Setpoint, seconds: f64) {
        let n = (seconds / q.config().physics_step_s).round() as usize;
        for _ in 0..n {
            q.step(sp).unwrap();
        }
    }

    #[test]
    fn pid_converges_to_a_velocity_step() {
        let c = FlightConfig::default();
        let mut q = quad(&c);
        let sp = Setpoint {
            velocity_world_mps: DVec3::new(1.5, -0.5, 0.0),
            ..Setpoint::hover(1.0)
        };
        run(&mut q, &sp, 3.0);
        let v = q.state().velocity_mps;
        assert!((v - DVec3::new(1.5, -0.5, 0.0)).length() < 0.01, "{v}");
        assert!((q.state().position_m.z - 1.0).abs() < 0.01);
        // Step response: it must not overshoot wildly on the way.
        let mut q = quad(&c);
        let sp = Setpoint {
            velocity_world_mps: DVec3::new(2.0, 0.0, 0.0),
            ..Setpoint::hover(1.0)
        };
        let mut peak: f64 = 0.0;
        for _ in 0..1500 {
            q.step(&sp).unwrap();
            peak = peak.max(q.state().velocity_mps.x);
        }
        assert!(peak < 2.0 * 1.1, "overshoot {peak}");
        assert!((q.state().velocity_mps.x - 2.0).abs() < 0.01);
    }

    #[test]
    fn limits_are_respected() {
        let c = FlightConfig {
            yaw_mode: YawMode::Velocity,
            max_yaw_from_goal_rad: std::f64::consts::PI,
            ..FlightConfig::default()
        };
        let mut q = quad(&c);
        let sp = Setpoint {
            velocity_world_mps: DVec3::new(50.0, 30.0, 0.0),
            ..Setpoint::hover(1.0)
        };
        let a_max = c.max_horizontal_accel_mps2();
        let mut prev = q.state().velocity_mps;
        for _ in 0..3000 {
            q.step(&sp).unwrap();
            let s = q.state();
            assert!(s.velocity_mps.length() <= c.max_speed_mps + 1e-9);
            assert!(s.thrust_accel_mps2.truncate().length() <= a_max + 1e-9);
            let (pitch, roll) = s.tilt_rad();
            assert!(pitch.abs() <= c.max_tilt_rad + 1e-9 && roll.abs() <= c.max_tilt_rad + 1e-9);
            // Velocity change per step bounded by thrust plus drag.
            let dv = (s.velocity_mps - prev).length() / c.physics_step_s;
            let drag_max = c.drag_linear_per_s * c.max_speed_mps
                + c.drag_quadratic_per_m * c.max_speed_mps.powi(2);
            assert!(dv <= a_max + drag_max + 1e-6, "dv/dt {dv}");
            prev = s.velocity_mps;
            assert!(s.yaw_rate_rad_s.abs() <= c.max_yaw_rate_rad_s + 1e-12);
        }
        assert!((q.state().velocity_mps.length() - c.max_speed_mps).abs() < 1e-6);
        // Heading follows the velocity direction.
        let want = 30f64.atan2(50.0);
        assert!(
            (q.state().yaw_rad - want).abs() < 1e-3,
            "{}",
            q.state().yaw_rad
        );
    }

    #[test]
    fn drag_gives_the_analytic_terminal_speed() {
        let c = FlightConfig {
            max_speed_mps: 100.0,
            drag_linear_per_s: 0.3,
            drag_quadratic_per_m: 0.2,
            ..FlightConfig::default()
        };
        let a = 2.0;
        let mut q = quad(&c);
        for _ in 0..20_000 {
            q.step_open_loop(DVec3::new(0.0, a, 0.0)).unwrap();
        }
        let want = (-0.3 + (0.09f64 + 4.0 * 0.2 * a).sqrt()) / (2.0 * 0.2);
        assert!((c.terminal_speed_mps(a) - want).abs() < 1e-12);
        let got = q.state().velocity_mps.y;
        assert!((got - want).abs() < 1e-6, "{got} vs {want}");
        // Linear drag alone: a / k₁.
        let c = FlightConfig {
            max_speed_mps: 100.0,
            drag_linear_per_s: 0.5,
            drag_quadratic_per_m: 0.0,
            ..FlightConfig::default()
        };
        let mut q = quad(&c);
        for _ in 0..20_000 {
            q.step_open_loop(DVec3::new(a, 0.0, 0.0)).unwrap();
        }
        assert!((q.state().velocity_mps.x - a / 0.5).abs() < 1e-6);
    }

    #[test]
    fn yaw_modes_turn_towards_their_reference() {
        let goal = 0.8;
        let target = -0.6;
        let sp = Setpoint {
            velocity_world_mps: DVec3::new(0.0, 1.0, 0.0),
            goal_yaw_rad: Some(goal),
            target_yaw_rad: Some(target),
            hold_altitude_m: Some(1.0),
        };
        for (mode, max_from_goal, want) in [
            (YawMode::Goal, 0.0, goal),
            (YawMode::Target, 2.0, target),
            (YawMode::Velocity, 2.0, std::f64::consts::FRAC_PI_2),
            (YawMode::Fixed, 0.0, 0.0),
            // Held within 0.35 rad of the goal's heading.
            (YawMode::Target, 0.35, goal - 0.35),
            (YawMode::Velocity, 0.35, goal + 0.35),
        ] {
            let c = FlightConfig {
                yaw_mode: mode,
                max_yaw_from_goal_rad: max_from_goal,
                ..FlightConfig::default()
            };
            let mut q = quad(&c);
            run(&mut q, &sp, 4.0);
            let yaw = q.state().yaw_rad;
            assert!((yaw - want).abs() < 1e-3, "{mode:?}: {yaw} vs {want}");
        }
        // The turn is rate-limited: after 0.1 s at most 0.15 rad.
        let mut q = quad(&FlightConfig::default());
        run(&mut q, &sp, 0.1);
        assert!(q.state().yaw_rad.abs() <= 0.15 + 1e-12);
    }

    #[test]
    fn body_frame_and_angles() {
        let v = body_flu_to_world([1.0, 0.0, 0.0], std::f64::consts::FRAC_PI_2);
        assert!((v - DVec3::Y).length() < 1e-12);
        let v = body_flu_to_world([0.0, 1.0, 0.5], 0.0);
        assert!((v - DVec3::new(0.0, 1.0, 0.5)).length() < 1e-12);
        assert!((wrap_angle_rad(3.0 * std::f64::consts::PI) - std::f64::consts::PI).abs() < 1e-12);
        assert!((wrap_angle_rad(-0.1) + 0.1).abs() < 1e-12);
        // The camera pose is level and follows the heading.
        let s = DroneState::at_rest(DVec3::new(1.0, 2.0, 1.0), 0.3);
        let p = s.camera_pose();
        assert!(p.is_level() && p.yaw_rad == 0.3 && p.position_m == s.position_m);
    }

    #[test]
    fn non_finite_input_is_an_error_not_a_panic() {
        let mut q = quad(&FlightConfig::default());
        let sp = Setpoint {
            velocity_world_mps: DVec3::new(f64::NAN, 0.0, 0.0),
            ..Setpoint::hover(1.0)
        };
        assert!(matches!(q.step(&sp), Err(NavError::NonFinite { .. })));
        let bad = FlightConfig {
            max_speed_mps: -1.0,
            ..FlightConfig::default()
        };
        let err = Quadrotor::new(&bad, DroneState::at_rest(DVec3::ZERO, 0.0)).unwrap_err();
        assert!(err.to_string().contains("flight.max_speed_mps"), "{err}");
    }
}
