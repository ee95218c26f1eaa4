use blurnav_core::ConfigError;
use thiserror::Error;

/// Everything that can go wrong in the perception step. Every variant names
/// the offending event (its index in the slice passed in) or field, with the
/// values involved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FocusError {
    /// The camera or perception configuration fails validation.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The four arrays of an [`EventSlice`](blurnav_core::EventSlice) differ in length.
    #[error(
        "event slice arrays differ in length: t_us {t_us}, x {x}, y {y}, on {on} (they must be equal)"
    )]
    SliceLengthMismatch {
        /// Length of `t_us`.
        t_us: usize,
        /// Length of `x`.
        x: usize,
        /// Length of `y`.
        y: usize,
        /// Length of `on`.
        on: usize,
    },
    /// An event is older than one already seen (events must come in time order).
    #[error("event {index} is out of time order: t = {t_us} µs comes after t = {previous_t_us} µs")]
    OutOfOrder {
        /// Index of the event in the slice passed in.
        index: usize,
        /// Its timestamp, µs.
        t_us: i64,
        /// The latest timestamp seen before it, µs.
        previous_t_us: i64,
    },
    /// An event lies outside the sensor.
    #[error("event {index} at pixel ({x}, {y}) lies outside the {width_px}×{height_px} sensor")]
    OutOfRange {
        /// Index of the event in the slice passed in.
        index: usize,
        /// Its column.
        x: u16,
        /// Its row.
        y: u16,
        /// Sensor width, pixels.
        width_px: usize,
        /// Sensor height, pixels.
        height_px: usize,
    },
    /// An event passed to [`process_window`](crate::Perception::process_window)
    /// lies outside `[t_start_us, t_end_us)`.
    #[error("event {index} at t = {t_us} µs lies outside the window [{t_start_us}, {t_end_us}) µs")]
    OutsideWindow {
        /// Index of the event in the slice passed in.
        index: usize,
        /// Its timestamp, µs.
        t_us: i64,
        /// Window start, µs (inclusive).
        t_start_us: i64,
        /// Window end, µs (exclusive).
        t_end_us: i64,
    },
    /// A window with `t_end_us <= t_start_us`.
    #[error(
        "empty or reversed window [{t_start_us}, {t_end_us}) µs: the end must exceed the start"
    )]
    EmptyWindow {
        /// Window start, µs.
        t_start_us: i64,
        /// Window end, µs.
        t_end_us: i64,
    },
    /// A timestamp so close to `i64::MIN` or `i64::MAX` that window
    /// arithmetic would overflow.
    #[error("event {index} at t = {t_us} µs is too close to the ends of the i64 time range")]
    TimestampOverflow {
        /// Index of the event in the slice passed in.
        index: usize,
        /// Its timestamp, µs.
        t_us: i64,
    },
    /// Images or buffers whose sizes do not fit together.
    #[error("geometry mismatch: {reason}")]
    Geometry {
        /// What does not fit, with the sizes.
        reason: String,
    },
}
