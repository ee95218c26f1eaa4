use std::path::PathBuf;

use blurnav_core::ConfigError;
use thiserror::Error;

/// Everything that can go wrong building, loading or saving a scene.
#[derive(Debug, Error)]
pub enum SceneError {
    /// A parameter or scene field failed validation; the field path is in the error.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The generator could not fit the requested number of trunks.
    #[error(
        "could not place {requested} trunks with min_spacing_m = {min_spacing_m} in the fill region \
         (placed {placed} after {attempts} attempts); lower density_per_100m2 or min_spacing_m"
    )]
    TooDense {
        /// Trunks asked for (density × fill area).
        requested: usize,
        /// Trunks that fit.
        placed: usize,
        /// Random placements tried.
        attempts: usize,
        /// The spacing that was enforced, metres.
        min_spacing_m: f64,
    },
    /// A scene file could not be read or written.
    #[error("scene file {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A scene file is not valid TOML for the scene format.
    #[error("scene file {path}: {message}")]
    Parse {
        /// The file (`<string>` when parsed from memory).
        path: PathBuf,
        /// The parser's message, with line and column.
        message: String,
    },
    /// The scene could not be written as TOML.
    #[error("cannot serialise scene: {0}")]
    Serialise(String),
}
