//! NumPy `.npy` structured arrays of events.
//!
//! Reads any 1-D structured array with fields named `t` (or `ts`,
//! `timestamp`, `time`, `t_us`), `x`, `y` and `p` (or `pol`, `polarity`,
//! `on`), in any order, of any integer, float or bool dtype and either byte
//! order; padding fields are skipped. Integer times are µs (Tonic's
//! convention); float times are seconds. Writes Tonic's layout
//! `[('x', '<i2'), ('y', '<i2'), ('t', '<i8'), ('p', '|b1')]`, so
//! `tonic` and `numpy.load` read it directly. The format has no place for
//! metadata: only the events survive a round trip.

mod decoder;
mod encoder;
mod header;

pub(crate) use decoder::open;
pub(crate) use encoder::NpyEncoder;
