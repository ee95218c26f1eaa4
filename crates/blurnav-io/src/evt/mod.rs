//! Prophesee raw files: EVT 2.0, EVT 2.1 and EVT 3.0 after a `%` header.
//!
//! The header is `% key value` lines, ending at `% end` (newer files) or at
//! the first line not starting with `%` (older ones). The sensor size comes
//! from `format` (`EVT3;height=720;width=1280`), `geometry` (`1280x720`),
//! or, when neither is there, from `system_ID` (0x15 → Gen3 640×480,
//! 0x30 → Gen4.1 1280×720).

mod encoder;
mod evt2;
mod evt21;
mod evt3;

pub(crate) use encoder::{Evt2Encoder, Evt3Encoder};

use crate::error::FResult;
use crate::meta::parse_date_time_us;
use crate::reader::{Chunks, Decoder, Source, read_percent_header};
use crate::{Format, Metadata};

/// Sensor sizes by Prophesee `system_ID` (decimal or `0x` hex in headers).
fn geometry_of_system_id(id: u32) -> Option<(u32, u32)> {
    match id {
        0x15 => Some((640, 480)),  // Gen3 CD (PSEE 3.0 VGA)
        0x30 => Some((1280, 720)), // Gen4.1 EVK3 HD
        _ => None,
    }
}

fn parse_uint(s: &str) -> Option<u32> {
    let s = s.trim();
    match s.strip_prefix("0x").or_else(|| s.strip_prefix("0X")) {
        Some(h) => u32::from_str_radix(h, 16).ok(),
        None => s.parse().ok(),
    }
}

/// Metadata from Prophesee `%` header fields (shared with DAT).
pub(crate) fn metadata_from_header(format: Format, fields: Vec<(String, String)>) -> Metadata {
    let mut m = Metadata::new(format);
    let mut system = None;
    let (mut plugin, mut serial) = (None, None);
    for (k, v) in &fields {
        match k.to_ascii_lowercase().as_str() {
            "format" => {
                for part in v.split(';') {
                    if let Some((key, val)) = part.split_once('=') {
                        match key.trim() {
                            "width" => m.width = parse_uint(val),
                            "height" => m.height = parse_uint(val),
                            _ => {}
                        }
                    }
                }
            }
            "geometry" => {
                if let Some((w, h)) = v.split_once('x') {
                    m.width = parse_uint(w);
                    m.height = parse_uint(h);
                }
            }
            "width" => m.width = parse_uint(v),
            "height" => m.height = parse_uint(v),
            "system_id" => system = parse_uint(v),
            "camera" => m.camera = Some(v.clone()),
            "plugin_name" => plugin = Some(v.clone()),
            "serial_number" => serial = Some(v.clone()),
            "date" => m.start_time_us = parse_date_time_us(v),
            _ => {}
        }
    }
    if (m.width.is_none() || m.height.is_none())
        && let Some((w, h)) = system.and_then(geometry_of_system_id)
    {
        m.width = Some(w);
        m.height = Some(h);
    }
    if m.camera.is_none() {
        m.camera = match (plugin, serial) {
            (Some(p), Some(s)) => Some(format!("{p}_{s}")),
            (p, s) => p.or(s),
        };
    }
    m.header = fields;
    m
}

/// Read the header and return the decoder of `format` positioned after it.
pub(crate) fn open(format: Format, src: Box<dyn Source>) -> FResult<(Metadata, Box<dyn Decoder>)> {
    let mut chunks = Chunks::new(src, 0, &[]);
    let (fields, _data_start) = read_percent_header(&mut chunks)?;
    // Older EVT 2.1 files (IMX636) store each 64-bit word as two
    // little-endian 32-bit halves, high half first; OpenEB marks them
    // `endianness=legacy` in the `format` field.
    let legacy = fields
        .iter()
        .any(|(k, v)| (k == "format" || k == "evt") && v.to_ascii_lowercase().contains("legacy"));
    let meta = metadata_from_header(format, fields);
    let dec: Box<dyn Decoder> = match format {
        Format::Evt2 => Box::new(evt2::Evt2Decoder::new(chunks)),
        Format::Evt21 => Box::new(evt21::Evt21Decoder::new(chunks, legacy)),
        _ => Box::new(evt3::Evt3Decoder::new(chunks)),
    };
    Ok((meta, dec))
}
