//! iniVation AEDAT 4.0 (DV): `#!AER-DAT4.0\r\n`, a `u32` length and an
//! IOHeader flatbuffer (compression, data-table position, XML info node),
//! then packets `i32 stream id, i32 size, payload`, each payload one LZ4
//! frame, one ZSTD frame or raw bytes holding a size-prefixed flatbuffer.
//! Only the first event stream (`typeIdentifier` `EVTS`) is decoded;
//! frames, IMU and trigger packets are skipped without decompression. The
//! optional file data table (packet offsets and time ranges) at the end is
//! used to skip packets outside a time window.

mod decoder;
mod encoder;
mod flatbuf;
mod lz4;
mod xml;

pub(crate) use decoder::open;
pub(crate) use encoder::Aedat4Encoder;

/// Packet compression of an AEDAT4 file (the IOHeader's `CompressionType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Aedat4Compression {
    /// Raw flatbuffers.
    None,
    /// One LZ4 frame per packet (DV's default).
    #[default]
    Lz4,
    /// LZ4 at a high level. Written with `lz4_flex`'s single level: the
    /// frame format is identical, only the ratio differs.
    Lz4High,
    /// One ZSTD frame per packet, level 3.
    Zstd,
    /// ZSTD at level 19.
    ZstdHigh,
}

impl Aedat4Compression {
    pub(crate) fn from_code(c: i32) -> Option<Self> {
        Some(match c {
            0 => Self::None,
            1 => Self::Lz4,
            2 => Self::Lz4High,
            3 => Self::Zstd,
            4 => Self::ZstdHigh,
            _ => return None,
        })
    }

    pub(crate) fn code(self) -> i32 {
        match self {
            Self::None => 0,
            Self::Lz4 => 1,
            Self::Lz4High => 2,
            Self::Zstd => 3,
            Self::ZstdHigh => 4,
        }
    }

    /// The name DV writes in the info node.
    pub fn name(self) -> &'static str {
        match self {
            Self::None => "NONE",
            Self::Lz4 => "LZ4",
            Self::Lz4High => "LZ4_HIGH",
            Self::Zstd => "ZSTD",
            Self::ZstdHigh => "ZSTD_HIGH",
        }
    }
}

/// Largest decompressed packet accepted: a declared or decompressed size
/// beyond this is an error, not an allocation (DV packets are kilobytes).
pub(crate) const MAX_PACKET_BYTES: usize = 1 << 28;
