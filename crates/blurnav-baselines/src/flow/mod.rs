//! The `flow` baseline: dense optical flow → de-rotation → inverse depth.

mod hs;
mod motion;
mod obstacles;

pub use hs::{HornSchunck, HornSchunckConfig};
pub use motion::BodyMotion;
pub use obstacles::{AmbiguousAs, FlowConfig, FlowObstacles};
