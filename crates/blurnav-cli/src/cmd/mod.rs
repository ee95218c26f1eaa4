//! One module per subcommand: each has `Args` (clap) and `run`.
pub mod demo;
pub mod config;
pub mod render;
pub mod events;
pub mod info;
pub mod convert;
pub mod sharpness;
pub mod perceive;
pub mod eval;
pub mod sweep;
