use blurnav_core::ConfigError;
use blurnav_eval::EvalError;
use thiserror::Error;

/// Everything that can go wrong setting up or running an experiment.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// A trial, the closed loop or one of its stages failed.
    #[error(transparent)]
    Eval(Box<EvalError>),
    /// A configuration value out of range (field path relative to the section).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A trial of the set failed to run; names the trial and method.
    #[error("trial {trial} ({density}), method {method}: {source}")]
    Trial {
        /// Trial index in the set.
        trial: usize,
        /// Density level.
        density: String,
        /// Method name.
        method: String,
        /// What failed.
        source: Box<EvalError>,
    },
    /// A text argument (method, density, sweep parameter, value list) did not parse.
    #[error("{what}: cannot parse `{text}`: {reason}")]
    Parse {
        /// What was being parsed.
        what: &'static str,
        /// The text.
        text: String,
        /// Why.
        reason: String,
    },
    /// Drawing a figure failed.
    #[error("{figure}: {source}")]
    Viz {
        /// The figure.
        figure: String,
        /// What went wrong.
        source: blurnav_viz::VizError,
    },
    /// Serialising a report failed.
    #[error("cannot write {what} as JSON: {message}")]
    Json {
        /// The report.
        what: &'static str,
        /// The serialiser's message.
        message: String,
    },
}

impl From<EvalError> for ExperimentError {
    fn from(e: EvalError) -> Self {
        Self::Eval(Box::new(e))
    }
}
