//! The crate's one error type.

use std::path::PathBuf;

/// Everything that can go wrong while drawing or writing a picture.
#[derive(Debug, thiserror::Error)]
pub enum VizError {
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// The PNG encoder refused the image.
    #[error("PNG encoding of a {width}×{height} image failed: {source}")]
    PngEncode {
        /// Image width in pixels.
        width: usize,
        /// Image height in pixels.
        height: usize,
        /// The encoder's error.
        #[source]
        source: png::EncodingError,
    },
    /// A PNG stream could not be decoded.
    #[error("PNG decoding failed: {0}")]
    PngDecode(#[from] png::DecodingError),
    /// The GIF encoder failed (frame {frame}).
    #[error("GIF encoding failed at frame {frame}: {source}")]
    Gif {
        /// Index of the frame being written (0-based).
        frame: usize,
        /// The encoder's error.
        #[source]
        source: gif::EncodingError,
    },
    /// plotters failed while drawing a chart.
    #[error("drawing the chart '{chart}' failed: {reason}")]
    Plot {
        /// Which chart (its title or kind).
        chart: String,
        /// plotters' message.
        reason: String,
    },
    /// An argument is out of range or inconsistent; `what` names it.
    #[error("invalid {what}: {reason}")]
    Invalid {
        /// The argument or field, e.g. `paths[2].points_xy_m[5]`.
        what: String,
        /// Why it was rejected, with the offending values.
        reason: String,
    },
}

impl VizError {
    /// Shorthand for [`VizError::Invalid`].
    pub fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Invalid {
            what: what.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn plot(chart: &str, e: impl std::fmt::Display) -> Self {
        Self::Plot {
            chart: chart.to_string(),
            reason: e.to_string(),
        }
    }
}
