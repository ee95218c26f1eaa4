//! # blurnav-io
//!
//! Read and write the files event cameras and datasets produce, so that
//! blurnav's perception runs on real recordings: iniVation AEDAT4 (DV) and
//! AEDAT 2.0/3.1, Prophesee EVT 2.0/2.1/3.0 raw and DAT, `t x y p` text and
//! CSV, NumPy `.npy`, HDF5. The format is told by the content (magic bytes,
//! the `%` header) with the extension as a hint.
//!
//! ```
//! use blurnav_core::{Event, EventBuffer};
//! use blurnav_io::{Format, Metadata, OpenOptions, WriteOptions};
//!
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("events.raw"); // `.raw` is written as EVT 3.0
//! let events: EventBuffer = (0..1000)
//!     .map(|i| Event { t_us: 10 * i, x: (i % 640) as u16, y: (i % 480) as u16, on: i % 3 == 0 })
//!     .collect();
//! let meta = Metadata::new(Format::Evt3).with_resolution(640, 480);
//! blurnav_io::write_all(&path, &meta, &events)?;
//!
//! // The common case: format from the header, all events.
//! let (read_meta, read) = blurnav_io::read_all(&path)?;
//! assert_eq!(read_meta.format, Format::Evt3);
//! assert_eq!(read_meta.resolution(), Some((640, 480)));
//! assert_eq!(read, events);
//!
//! // Options: a time window, small batches, streamed.
//! let mut reader = OpenOptions::new()
//!     .time_window_us(2_000, 3_000)
//!     .batch_events(64)
//!     .open(&path)?;
//! let mut batch = EventBuffer::new();
//! let mut n = 0;
//! while reader.next_batch(&mut batch)? {
//!     assert!(batch.len() <= 64);
//!     n += batch.len();
//! }
//! assert_eq!(n, 100);
//!
//! // Writing with options: another format, a chosen resolution.
//! let csv = dir.path().join("events.txt");
//! WriteOptions::new().format(Format::Csv).resolution(640, 480).write_all(&csv, &events)?;
//! assert_eq!(blurnav_io::read_all(&csv)?.1, events);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! ## Formats
//!
//! One table, [`FORMATS`], holds each format's names, extensions and
//! capabilities; [`Format`]'s parsing and printing, detection by
//! extension, the writable check and the error messages all read it.
//!
//! | name | aliases | extensions | read | write | notes |
//! |---|---|---|---|---|---|
//! | `aedat4` | `aedat4.0` | `.aedat4` | yes | yes | none, LZ4, LZ4-high, ZSTD, ZSTD-high; first event stream; data table = time index (dv-processing reads our files) |
//! | `aedat2` | `aedat2.0`, `aedat` | `.aedat`, `.aedat2` | yes | — | DVS128 and DAVIS address layouts |
//! | `aedat3` | `aedat3.1` | `.aedat3` | yes | — | polarity packets |
//! | `evt3` | `evt3.0` | `.raw` | yes | yes | `%` headers with or without `% end` |
//! | `evt2` | `evt2.0` | `.raw` | yes | yes | |
//! | `evt21` | `evt2.1` | `.raw` | yes | — | both word orders |
//! | `dat` | | `.dat` | yes | — | CD / Event2D |
//! | `text` | `txt` | `.txt` | yes | yes | `t[s] x y p` lines |
//! | `csv` | | `.csv` | yes | yes | named columns with a time unit |
//! | `npy` | `numpy` | `.npy` | yes | yes | structured arrays, any field order and dtype (Tonic's layout written) |
//! | `hdf5` | `h5` | `.h5`, `.hdf5` | feature `hdf5` | feature `hdf5` | `/events/{x,y,t,p}` (DSEC), `/CD/events` (Prophesee, not ECF), `/raw_events`; without the feature detected, then refused |
//!
//! `.raw` is shared by the three EVT rows: a read needs the `%` header to
//! tell them apart, a write by extension alone makes EVT 3.0.
//!
//! ## Streaming, seeking, streams
//!
//! Every reader is a streaming state machine: [`open`] (or
//! [`OpenOptions`]) returns an [`EventReader`] whose
//! [`next_batch`](EventReader::next_batch) refills the caller's
//! [`EventBuffer`] (structure of arrays), so memory stays bounded on any
//! file size. AEDAT4 files with a data table are indexed by time:
//! [`EventReader::seek_to_time_us`] jumps there and a time window skips
//! packets undecoded; other formats have no index, so seeking is refused
//! with an error naming the format and a time window scans.
//!
//! Decoders read their [`Source`] forward, so a forward-only reader (a
//! socket, a pipe) wrapped in [`Stream`] feeds the same batch reader as a
//! file ([`OpenOptions::open_stream`]); only HDF5 and AEDAT4's data table
//! need random access.
//!
//! Malformed input gives an [`IoError`] naming the file and the byte offset
//! (or line, or HDF5 object), never a panic; sizes declared in a file are
//! checked against what the file can hold before anything is allocated.

#![warn(missing_docs, clippy::missing_errors_doc)]

mod aedat2;
mod aedat4;
mod dat;
mod detect;
mod error;
mod evt;
mod format;
#[cfg(feature = "hdf5")]
mod hdf5;
mod meta;
mod npy;
mod options;
mod output;
mod packed;
mod reader;
mod source;
mod stats;
mod text;
mod writer;

use std::path::Path;

use blurnav_core::EventBuffer;

pub use aedat4::{Aedat4Compression, Aedat4StreamEncoder};
pub use error::IoError;
pub use format::{ALL_FORMATS, FORMATS, Format, FormatInfo, readable_names, writable_names};
pub use meta::Metadata;
pub use options::{OpenOptions, WriteOptions};
pub use packed::PackedEvent;
pub use reader::{DEFAULT_BATCH_EVENTS, EventReader};
pub use source::{RandomAccess, Source, Stream};
pub use stats::{RecordingStats, StatsAccumulator, summarize};
pub use writer::{EventWriter, Sink};

use error::{FResult, Fault};

/// Open a recording for streaming, its format told by its content (the
/// extension as a hint): [`OpenOptions::new`]`().open(path)`.
///
/// # Errors
///
/// As [`OpenOptions::open`].
pub fn open(path: impl AsRef<Path>) -> Result<EventReader, IoError> {
    OpenOptions::new().open(path)
}

/// Read a whole recording into memory, its format told by its content.
///
/// # Errors
///
/// As [`OpenOptions::open`] and [`EventReader::next_batch`].
pub fn read_all(path: impl AsRef<Path>) -> Result<(Metadata, EventBuffer), IoError> {
    OpenOptions::new().read_all(path)
}

/// Create `path` in the format its extension names (`.raw` is EVT 3.0)
/// with `meta`'s facts in its header, and write the header.
///
/// # Errors
///
/// As [`WriteOptions::create`].
pub fn create(path: impl AsRef<Path>, meta: &Metadata) -> Result<EventWriter, IoError> {
    WriteOptions::new().metadata(meta).create(path)
}

/// Write a whole recording in the format `path`'s extension names.
///
/// # Errors
///
/// As [`WriteOptions::write_all`].
pub fn write_all(
    path: impl AsRef<Path>,
    meta: &Metadata,
    events: &EventBuffer,
) -> Result<(), IoError> {
    WriteOptions::new().metadata(meta).write_all(path, events)
}

/// The writer of a format that writes files by path rather than into a
/// sink (HDF5: `hdf5-pure` edits the file in place as it streams); `None`
/// for the others.
#[cfg_attr(not(feature = "hdf5"), allow(clippy::unnecessary_wraps))]
pub(crate) fn create_by_path(
    format: Format,
    path: &Path,
    meta: &Metadata,
) -> Result<Option<EventWriter>, IoError> {
    #[cfg(feature = "hdf5")]
    if format == Format::Hdf5 {
        let encoder = hdf5::Hdf5Encoder::create(path, meta).map_err(|f| f.at(path))?;
        return Ok(Some(EventWriter::from_encoder(
            Box::new(encoder),
            format,
            path,
        )));
    }
    let _ = (format, path, meta);
    Ok(None)
}

/// The decoder of `format`, positioned after the header.
pub(crate) fn decoder_for(
    format: Format,
    source: Box<dyn Source>,
) -> FResult<(Metadata, Box<dyn reader::Decoder>)> {
    match format {
        Format::Text | Format::Csv => text::open(format, source),
        Format::Npy => npy::open(source),
        Format::Evt2 | Format::Evt21 | Format::Evt3 => evt::open(format, source),
        Format::Dat => dat::open(source),
        Format::Aedat4 => aedat4::open(source),
        Format::Aedat2 | Format::Aedat3 => aedat2::open(format, source),
        #[cfg(feature = "hdf5")]
        Format::Hdf5 => hdf5::open(source),
        #[cfg(not(feature = "hdf5"))]
        Format::Hdf5 => Err(Fault::Unsupported {
            format,
            reason: "HDF5 support is off in this build; rebuild blurnav-io with the `hdf5` feature"
                .into(),
        }),
    }
}

/// The encoder of `format`, header written.
pub(crate) fn encoder_for(
    format: Format,
    sink: Box<dyn Sink>,
    meta: &Metadata,
    compression: Aedat4Compression,
) -> FResult<Box<dyn writer::Encoder>> {
    Ok(match format {
        Format::Text | Format::Csv => Box::new(text::TextEncoder::new(format, sink, meta)?),
        Format::Npy => Box::new(npy::NpyEncoder::new(sink)?),
        Format::Evt2 => Box::new(evt::Evt2Encoder::new(sink, meta)?),
        Format::Aedat4 => Box::new(aedat4::Aedat4Encoder::new(sink, meta, compression)?),
        Format::Evt3 => Box::new(evt::Evt3Encoder::new(sink, meta)?),
        #[cfg(feature = "hdf5")]
        Format::Hdf5 => Box::new(hdf5::Hdf5Encoder::new(sink, meta)?),
        f => {
            return Err(Fault::Unsupported {
                format: f,
                reason: format!("read-only format; writable: {}", writable_names()),
            });
        }
    })
}
