//! One module per subcommand: each has `Args` (clap) and `run`.
pub mod config;
pub mod convert;
pub mod demo;
pub mod eval;
pub mod events;
pub mod info;
pub mod perceive;
pub mod render;
pub mod sharpness;
pub mod sweep;
