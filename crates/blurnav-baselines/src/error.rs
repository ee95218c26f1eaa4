use blurnav_core::ConfigError;
use thiserror::Error;

/// Everything that can go wrong when building or running a baseline
/// obstacle map. Messages name the input and the offending values.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BaselineError {
    /// A configuration field failed validation (the field path is in it).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// An input image does not have the camera's resolution.
    #[error(
        "{what}: image is {got_width}×{got_height} px, expected the camera's {want_width}×{want_height} px"
    )]
    SizeMismatch {
        /// Which input (`depth`, `previous frame`, …).
        what: &'static str,
        /// Width of the image given.
        got_width: usize,
        /// Height of the image given.
        got_height: usize,
        /// Width expected.
        want_width: usize,
        /// Height expected.
        want_height: usize,
    },
    /// An image whose `data` length disagrees with `width × height`
    /// (its fields are public, so this can be built by hand).
    #[error("{what}: data holds {got} values but width×height = {want}")]
    MalformedImage {
        /// Which input.
        what: &'static str,
        /// `data.len()`.
        got: usize,
        /// `width * height`.
        want: usize,
    },
    /// An image too small for the computation asked of it.
    #[error("{what}: {width}×{height} px is too small (each side needs at least {min_px} px)")]
    TooSmall {
        /// Which input.
        what: &'static str,
        /// Width given.
        width: usize,
        /// Height given.
        height: usize,
        /// Smallest side accepted.
        min_px: usize,
    },
    /// A frame holds NaN or infinite luminance.
    #[error("{what}: luminance is not finite (first bad pixel at index {index}, value {value})")]
    NonFiniteFrame {
        /// Which input.
        what: &'static str,
        /// Row-major index of the first bad pixel.
        index: usize,
        /// Its value.
        value: f32,
    },
    /// A motion input (frame interval, velocity, rates) is not usable.
    #[error("motion: `{field}` {reason}")]
    BadMotion {
        /// The offending field (`dt_s`, `velocity_mps`, …).
        field: &'static str,
        /// What is wrong, with the value.
        reason: String,
    },
    /// The ONNX model could not be loaded or run, or gave an output of an
    /// unexpected shape.
    #[cfg(feature = "onnx")]
    #[error("ONNX model {path}: {reason}")]
    Model {
        /// The model file, as configured.
        path: std::path::PathBuf,
        /// What went wrong (tract's message, or the shape found).
        reason: String,
    },
}

/// Check `image` is `want_width × want_height` with a consistent buffer.
pub(crate) fn check_image<T>(
    what: &'static str,
    image: &blurnav_core::Image<T>,
    want_width: usize,
    want_height: usize,
) -> Result<(), BaselineError> {
    if image.data.len() != image.width * image.height {
        return Err(BaselineError::MalformedImage {
            what,
            got: image.data.len(),
            want: image.width * image.height,
        });
    }
    if image.width != want_width || image.height != want_height {
        return Err(BaselineError::SizeMismatch {
            what,
            got_width: image.width,
            got_height: image.height,
            want_width,
            want_height,
        });
    }
    Ok(())
}

/// Every luminance value finite.
pub(crate) fn check_finite_frame(what: &'static str, data: &[f32]) -> Result<(), BaselineError> {
    match data.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(BaselineError::NonFiniteFrame {
            what,
            index,
            value: data[index],
        }),
    }
}
