//! Which format a file is in: told by its content first, its extension second.

use std::fmt;
use std::io::Read;
use std::path::Path;
use std::str::FromStr;

use crate::IoError;

/// A recording format blurnav reads (and, for some, writes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Format {
    /// iniVation AEDAT 4.0 (DV): packets of flatbuffers, optionally LZ4/ZSTD.
    Aedat4,
    /// iniVation/jAER AEDAT 2.0: big-endian `u32 address, u32 t` pairs.
    Aedat2,
    /// iniVation AEDAT 3.1 (cAER): typed packets; polarity packets decoded.
    Aedat3,
    /// Prophesee EVT 2.0 raw (32-bit words).
    Evt2,
    /// Prophesee EVT 2.1 raw (64-bit words with 32-pixel masks).
    Evt21,
    /// Prophesee EVT 3.0 raw (16-bit words).
    Evt3,
    /// Prophesee DAT (CD / Event2D, 8 bytes per event).
    Dat,
    /// Whitespace-separated `t x y p` per line, `t` in seconds (RPG layout).
    #[default]
    Text,
    /// Comma-separated values with a header line naming columns and units.
    Csv,
    /// NumPy `.npy` structured array.
    Npy,
    /// HDF5 (needs the `hdf5` cargo feature).
    Hdf5,
}

/// Every format, in a fixed order (for help texts and tests).
pub const ALL_FORMATS: [Format; 11] = [
    Format::Aedat4,
    Format::Aedat2,
    Format::Aedat3,
    Format::Evt2,
    Format::Evt21,
    Format::Evt3,
    Format::Dat,
    Format::Text,
    Format::Csv,
    Format::Npy,
    Format::Hdf5,
];

impl Format {
    /// The short name accepted by [`FromStr`] and printed by [`Display`](fmt::Display).
    pub fn name(self) -> &'static str {
        match self {
            Format::Aedat4 => "aedat4",
            Format::Aedat2 => "aedat2",
            Format::Aedat3 => "aedat3",
            Format::Evt2 => "evt2",
            Format::Evt21 => "evt21",
            Format::Evt3 => "evt3",
            Format::Dat => "dat",
            Format::Text => "text",
            Format::Csv => "csv",
            Format::Npy => "npy",
            Format::Hdf5 => "hdf5",
        }
    }

    /// The usual file extension (without the dot).
    pub fn extension(self) -> &'static str {
        match self {
            Format::Aedat4 => "aedat4",
            Format::Aedat2 | Format::Aedat3 => "aedat",
            Format::Evt2 | Format::Evt21 | Format::Evt3 => "raw",
            Format::Dat => "dat",
            Format::Text => "txt",
            Format::Csv => "csv",
            Format::Npy => "npy",
            Format::Hdf5 => "h5",
        }
    }

    /// True when [`create_writer`](crate::create_writer) can write it in
    /// this build.
    pub fn is_writable(self) -> bool {
        matches!(
            self,
            Format::Aedat4 | Format::Evt2 | Format::Evt3 | Format::Text | Format::Csv | Format::Npy
        ) || (cfg!(feature = "hdf5") && self == Format::Hdf5)
    }

    /// Tell the format of a file: magic bytes and header first, the
    /// extension only when the content is not conclusive.
    pub fn detect(path: &Path) -> Result<Format, IoError> {
        let mut head = Vec::with_capacity(SNIFF_BYTES);
        let file = std::fs::File::open(path).map_err(|source| IoError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        file.take(SNIFF_BYTES as u64)
            .read_to_end(&mut head)
            .map_err(|source| IoError::Io {
                path: path.to_path_buf(),
                source,
            })?;
        let ext = path.extension().and_then(|e| e.to_str());
        Format::detect_bytes(&head, ext).ok_or_else(|| IoError::UnknownFormat {
            path: path.to_path_buf(),
            reason: describe_head(&head, ext),
        })
    }

    /// Tell the format from the first bytes of a file (a few KiB suffice)
    /// and an optional extension hint (without the dot).
    pub fn detect_bytes(head: &[u8], extension: Option<&str>) -> Option<Format> {
        if let Some(f) = detect_content(head) {
            return Some(f);
        }
        let ext = extension?.to_ascii_lowercase();
        Some(match ext.as_str() {
            "aedat4" => Format::Aedat4,
            "aedat" | "aedat2" => Format::Aedat2,
            "aedat3" => Format::Aedat3,
            "dat" => Format::Dat,
            "txt" => Format::Text,
            "csv" => Format::Csv,
            "npy" => Format::Npy,
            "h5" | "hdf5" => Format::Hdf5,
            // `.raw` is EVT 2.0, 2.1 or 3.0: only the header can tell.
            _ => return None,
        })
    }
}

/// How many leading bytes [`Format::detect`] reads.
const SNIFF_BYTES: usize = 8192;

fn detect_content(head: &[u8]) -> Option<Format> {
    if head.starts_with(b"#!AER-DAT4") {
        return Some(Format::Aedat4);
    }
    if head.starts_with(b"#!AER-DAT3") {
        return Some(Format::Aedat3);
    }
    if head.starts_with(b"#!AER-DAT2") {
        return Some(Format::Aedat2);
    }
    if head.starts_with(b"\x93NUMPY") {
        return Some(Format::Npy);
    }
    if head.starts_with(b"\x89HDF\r\n\x1a\n") {
        return Some(Format::Hdf5);
    }
    if head.first() == Some(&b'%') {
        return detect_prophesee(head);
    }
    detect_text(head)
}

/// `%` header lines: EVT raw files say `evt 2.0` / `format EVT3…`; DAT
/// files say `Data file containing …` or carry only `Version`/`Date`.
fn detect_prophesee(head: &[u8]) -> Option<Format> {
    let mut saw_dat_hint = false;
    for line in head.split(|&b| b == b'\n') {
        if line.first() != Some(&b'%') {
            break;
        }
        let text = String::from_utf8_lossy(line).to_ascii_lowercase();
        let text = text.trim_start_matches('%').trim();
        if let Some(v) = text.strip_prefix("evt") {
            match v.trim() {
                "2.0" | "2" => return Some(Format::Evt2),
                "2.1" | "21" => return Some(Format::Evt21),
                "3.0" | "3" => return Some(Format::Evt3),
                _ => {}
            }
        }
        if let Some(v) = text.strip_prefix("format") {
            let v = v.trim();
            if v.starts_with("evt21") {
                return Some(Format::Evt21);
            }
            if v.starts_with("evt3") {
                return Some(Format::Evt3);
            }
            if v.starts_with("evt2") {
                return Some(Format::Evt2);
            }
        }
        if text.starts_with("data file containing") || text.starts_with("version") {
            saw_dat_hint = true;
        }
        if text == "end" {
            break;
        }
    }
    saw_dat_hint.then_some(Format::Dat)
}

fn detect_text(head: &[u8]) -> Option<Format> {
    // Cut at the last newline so a multi-byte character split by the sniff
    // window does not make valid UTF-8 look binary.
    let cut = head
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(head.len(), |i| i + 1);
    let text = std::str::from_utf8(&head[..cut]).ok()?;
    if text.bytes().any(|b| b < 0x09 || (b > 0x0d && b < 0x20)) {
        return None;
    }
    let first = text
        .lines()
        .map(str::trim)
        .find(|l| !l.is_empty() && !l.starts_with('#'))?;
    if first.contains(',') {
        return Some(Format::Csv);
    }
    let fields: Vec<&str> = first.split_ascii_whitespace().collect();
    let numeric = fields.iter().all(|f| f.parse::<f64>().is_ok());
    (numeric && (fields.len() == 4 || fields.len() == 2)).then_some(Format::Text)
}

fn describe_head(head: &[u8], ext: Option<&str>) -> String {
    let shown: String = head
        .iter()
        .take(16)
        .map(|&b| if b.is_ascii_graphic() { b as char } else { '.' })
        .collect();
    format!("first bytes {shown:?}, extension {:?}", ext.unwrap_or(""))
}

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Format {
    type Err = IoError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let lower = s.trim().to_ascii_lowercase().replace(['-', '_', ' '], "");
        Ok(match lower.as_str() {
            "aedat4" | "aedat4.0" => Format::Aedat4,
            "aedat2" | "aedat2.0" | "aedat" => Format::Aedat2,
            "aedat3" | "aedat3.1" => Format::Aedat3,
            "evt2" | "evt2.0" => Format::Evt2,
            "evt21" | "evt2.1" => Format::Evt21,
            "evt3" | "evt3.0" => Format::Evt3,
            "dat" => Format::Dat,
            "text" | "txt" => Format::Text,
            "csv" => Format::Csv,
            "npy" | "numpy" => Format::Npy,
            "hdf5" | "h5" => Format::Hdf5,
            _ => {
                return Err(IoError::FormatName {
                    name: s.to_string(),
                    expected: ALL_FORMATS.map(Format::name).join(", "),
                });
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for f in ALL_FORMATS {
            assert_eq!(f.name().parse::<Format>().ok(), Some(f));
        }
        assert!("evt4".parse::<Format>().is_err());
        assert_eq!("EVT-3.0".parse::<Format>().ok(), Some(Format::Evt3));
    }

    #[test]
    fn content_beats_extension() {
        assert_eq!(
            Format::detect_bytes(b"#!AER-DAT4.0\r\n", Some("txt")),
            Some(Format::Aedat4)
        );
        assert_eq!(
            Format::detect_bytes(b"% evt 3.0\n% end\n", Some("dat")),
            Some(Format::Evt3)
        );
        assert_eq!(
            Format::detect_bytes(b"% format EVT21;height=720;width=1280\n", None),
            Some(Format::Evt21)
        );
        assert_eq!(
            Format::detect_bytes(b"% Version 2\n\x00\x08", None),
            Some(Format::Dat)
        );
        assert_eq!(
            Format::detect_bytes(b"0.1 3 4 1\n", Some("csv")),
            Some(Format::Text)
        );
        assert_eq!(
            Format::detect_bytes(b"t_us,x,y,p\n1,2,3,1\n", None),
            Some(Format::Csv)
        );
        assert_eq!(
            Format::detect_bytes(b"\x00\x01\x02", Some("npy")),
            Some(Format::Npy)
        );
        assert_eq!(Format::detect_bytes(b"\x00\x01\x02", Some("raw")), None);
    }
}
