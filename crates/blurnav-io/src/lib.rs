//! # blurnav-io
//!
//! Read and write the files event cameras and datasets produce, so that
//! blurnav's perception runs on real recordings: iniVation AEDAT4 (DV) and
//! AEDAT 2.0/3.1, Prophesee EVT 2.0/2.1/3.0 raw and DAT, `t x y p` text and
//! CSV, NumPy `.npy`. The format is told by the content (magic bytes, the
//! `%` header) with the extension as a hint.
//!
//! | format | read | write |
//! |---|---|---|
//! | AEDAT4: none, LZ4, LZ4-high, ZSTD, ZSTD-high; first event stream, other streams skipped; data table used for time windows | yes | yes (dv-processing 2.0.4 reads it back) |
//! | AEDAT 2.0 (DVS128, DAVIS layouts), AEDAT 3.1 (polarity packets) | yes | — |
//! | EVT 2.0, EVT 2.1 (both word orders), EVT 3.0; `%` headers with or without `% end` | yes | EVT 2.0, EVT 3.0 |
//! | DAT (CD / Event2D) | yes | — |
//! | text `t[s] x y p`, CSV with named columns and time unit | yes | yes |
//! | npy structured arrays, any field order and dtype | yes | yes (Tonic's layout) |
//! | HDF5 (cargo feature `hdf5`): `/events/{x,y,t,p}` (DSEC, `t_offset`), `/CD/events` compound (Prophesee; not the ECF codec), `/raw_events/{t,x,y,p}`; without the feature [`Format::Hdf5`] is detected, then refused | yes | yes (`/events/{x,y,t,p}`) |
//!
//! Every reader is a streaming state machine: [`open`] returns an
//! [`EventReader`] whose [`next_batch`](EventReader::next_batch) refills the
//! caller's [`EventBuffer`] (structure of arrays) so memory stays bounded on
//! any file size. Malformed input gives an [`IoError`] naming the file and
//! the byte offset (or line), never a panic; sizes declared in a file are
//! checked against what the file can hold before anything is allocated.
//!
//! ```
//! use blurnav_core::{Event, EventBuffer};
//! use blurnav_io::{Format, Metadata};
//!
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("events.raw");
//! let events: EventBuffer = (0..1000)
//!     .map(|i| Event { t_us: 10 * i, x: (i % 640) as u16, y: (i % 480) as u16, on: i % 3 == 0 })
//!     .collect();
//! let meta = Metadata::new(Format::Evt3).with_resolution(640, 480);
//! blurnav_io::write_all(&path, Some(Format::Evt3), &meta, &events)?;
//!
//! let (read_meta, read) = blurnav_io::read_all(&path, None)?; // format from the header
//! assert_eq!(read_meta.format, Format::Evt3);
//! assert_eq!(read_meta.resolution(), Some((640, 480)));
//! assert_eq!(read, events);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod aedat2;
mod aedat4;
mod dat;
mod error;
mod evt;
mod format;
#[cfg(feature = "hdf5")]
mod hdf5;
mod meta;
mod npy;
mod reader;
mod stats;
mod text;
mod writer;

use std::path::Path;

use blurnav_core::EventBuffer;

pub use aedat4::Aedat4Compression;
pub use error::IoError;
pub use format::{ALL_FORMATS, Format};
pub use meta::Metadata;
pub use reader::{DEFAULT_BATCH_EVENTS, EventReader, Source};
pub use stats::{RecordingStats, StatsAccumulator, summarize};
pub use writer::{EventWriter, Sink};

use error::{FResult, Fault};

/// Open a recording for streaming. With `format` `None` the format is
/// detected from the content (extension as a hint).
pub fn open(path: &Path, format: Option<Format>) -> Result<EventReader, IoError> {
    let format = match format {
        Some(f) => f,
        None => Format::detect(path)?,
    };
    let file = std::fs::File::open(path).map_err(|source| IoError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    EventReader::from_source(Box::new(file), Some(format), path)
}

/// Read a whole recording into memory.
pub fn read_all(path: &Path, format: Option<Format>) -> Result<(Metadata, EventBuffer), IoError> {
    let mut reader = open(path, format)?;
    let mut events = EventBuffer::new();
    reader.read_to_end(&mut events)?;
    Ok((reader.metadata().clone(), events))
}

/// Create `path` and write its header. With `format` `None` the format
/// comes from the extension (`.raw` means EVT 3.0).
pub fn create_writer(
    path: &Path,
    format: Option<Format>,
    meta: &Metadata,
) -> Result<EventWriter, IoError> {
    let format = match format {
        Some(f) => f,
        None => format_for_output(path)?,
    };
    if !format.is_writable() {
        return Err(IoError::Unsupported {
            path: path.to_path_buf(),
            format,
            reason:
                "this format is read-only here (or, for HDF5, built without the `hdf5` feature); \
                     writable: aedat4, evt2, evt3, text, csv, npy, hdf5 (feature)"
                    .into(),
        });
    }
    #[cfg(feature = "hdf5")]
    if format == Format::Hdf5 {
        // Written by path (hdf5-pure edits the file in place as it streams).
        let encoder = hdf5::Hdf5Encoder::create(path, meta).map_err(|f| f.at(path))?;
        return Ok(EventWriter::from_encoder(Box::new(encoder), format, path));
    }
    EventWriter::to_sink(writer::file_sink(path)?, format, meta, path)
}

/// Create an AEDAT4 file with a chosen packet compression
/// ([`create_writer`] uses LZ4, DV's default).
pub fn create_aedat4_writer(
    path: &Path,
    meta: &Metadata,
    compression: Aedat4Compression,
) -> Result<EventWriter, IoError> {
    let encoder = aedat4::Aedat4Encoder::new(writer::file_sink(path)?, meta, compression)
        .map_err(|f| f.at(path))?;
    Ok(EventWriter::from_encoder(
        Box::new(encoder),
        Format::Aedat4,
        path,
    ))
}

/// Write a whole recording.
pub fn write_all(
    path: &Path,
    format: Option<Format>,
    meta: &Metadata,
    events: &EventBuffer,
) -> Result<(), IoError> {
    let mut w = create_writer(path, format, meta)?;
    w.write_batch(events)?;
    w.finish()
}

/// Encode a whole recording into memory (tests, benchmarks, network use).
pub fn encode_to_vec(
    format: Format,
    meta: &Metadata,
    events: &EventBuffer,
) -> Result<Vec<u8>, IoError> {
    let shared = writer::SharedCursor::default();
    let name = Path::new("<memory>");
    let mut w = EventWriter::to_sink(Box::new(shared.clone()), format, meta, name)?;
    w.write_batch(events)?;
    w.finish()?;
    Ok(shared.take())
}

/// The output format an extension names (writers have no content to sniff).
pub fn format_for_output(path: &Path) -> Result<Format, IoError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if ext == "raw" {
        return Ok(Format::Evt3);
    }
    Format::detect_bytes(&[], Some(&ext)).ok_or_else(|| IoError::UnknownFormat {
        path: path.to_path_buf(),
        reason: format!("output extension {ext:?} names no format"),
    })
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
) -> FResult<Box<dyn writer::Encoder>> {
    Ok(match format {
        Format::Text | Format::Csv => Box::new(text::TextEncoder::new(format, sink, meta)?),
        Format::Npy => Box::new(npy::NpyEncoder::new(sink)?),
        Format::Evt2 => Box::new(evt::Evt2Encoder::new(sink, meta)?),
        Format::Aedat4 => Box::new(aedat4::Aedat4Encoder::new(
            sink,
            meta,
            Aedat4Compression::Lz4,
        )?),
        Format::Evt3 => Box::new(evt::Evt3Encoder::new(sink, meta)?),
        #[cfg(feature = "hdf5")]
        Format::Hdf5 => Box::new(hdf5::Hdf5Encoder::new(sink, meta)?),
        f => {
            return Err(Fault::Unsupported {
                format: f,
                reason: "read-only format; writable: aedat4, evt2, evt3, text, csv, npy".into(),
            });
        }
    })
}
