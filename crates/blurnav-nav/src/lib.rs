//! # blurnav-nav
//!
//! How the robot flies: a quadrotor modelled as a point mass whose thrust
//! vector tilts within a limit (so horizontal acceleration is at most
//! `g·tan(tilt)`), follows the commanded acceleration through a first-order
//! attitude lag, and feels linear + quadratic drag; a per-axis PID tracks
//! the desired world velocity that the perception's velocity-space policy
//! asks for, with altitude held and the heading turned towards the
//! direction of travel. Collisions are the robot's sphere against the
//! scene's trunks, walls, floor and ceiling (`blurnav_scene::Scene::collision`).
//!
//! ```
//! use blurnav_core::DVec3;
//! use blurnav_nav::{DroneState, FlightConfig, Quadrotor, Setpoint};
//!
//! let config = FlightConfig::default();
//! let mut quad = Quadrotor::new(&config, DroneState::at_rest(DVec3::new(0.0, 0.0, 1.0), 0.0))?;
//! let setpoint = Setpoint {
//!     velocity_world_mps: DVec3::new(1.0, 0.0, 0.0),
//!     ..Setpoint::hover(config.altitude_m)
//! };
//! for _ in 0..1000 {
//!     quad.step(&setpoint)?; // 2 s at 500 Hz
//! }
//! assert!((quad.state().velocity_mps.x - 1.0).abs() < 0.02);
//! # Ok::<(), blurnav_nav::NavError>(())
//! ```

mod config;
mod flight;
mod model;

pub use config::{FlightConfig, GRAVITY_MPS2, PidGains, YawMode};
pub use flight::{Collision, GoalRegion, SegmentEnd, check_collision, fly_segment};
pub use model::{DroneState, Quadrotor, Setpoint, VelocityPid, body_flu_to_world, wrap_angle_rad};

use blurnav_core::ConfigError;
use thiserror::Error;

/// Everything that can go wrong while flying.
#[derive(Debug, Error)]
pub enum NavError {
    /// The `[flight]` configuration is invalid.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A state or command is NaN or infinite.
    #[error("{what} is not finite: {value:?}")]
    NonFinite {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: [f64; 3],
    },
}
