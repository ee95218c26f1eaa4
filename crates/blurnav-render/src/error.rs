use std::path::PathBuf;

use blurnav_core::{ConfigError, DVec3};
use blurnav_scene::Obstacle;
use thiserror::Error;

/// Everything that can go wrong setting up or running the renderer.
#[derive(Debug, Error)]
pub enum RenderError {
    /// The lens, render configuration or scene failed validation.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The camera centre is inside (or on) an obstacle, so no image exists.
    #[error("camera position [{:.3}, {:.3}, {:.3}] m is inside the {obstacle:?} (clearance {clearance_m:.3} m)", position_m.x, position_m.y, position_m.z)]
    PoseInsideObstacle {
        /// The camera centre, world metres.
        position_m: DVec3,
        /// What it is inside.
        obstacle: Obstacle,
        /// Signed distance to that surface (≤ 0), metres.
        clearance_m: f64,
    },
    /// The pose has a non-finite component.
    #[error(
        "camera pose must be finite, got position {position_m:?}, yaw {yaw_rad}, pitch {pitch_rad}, roll {roll_rad}"
    )]
    NonFinitePose {
        /// Position, metres.
        position_m: DVec3,
        /// Yaw, radians.
        yaw_rad: f64,
        /// Pitch, radians.
        pitch_rad: f64,
        /// Roll, radians.
        roll_rad: f64,
    },
    /// A texture image could not be opened.
    #[error("texture {path}: {source}")]
    TextureIo {
        /// The resolved file path.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A texture image could not be decoded.
    #[error("texture {path}: {message}")]
    TextureDecode {
        /// The resolved file path.
        path: PathBuf,
        /// What the decoder said.
        message: String,
    },
}
