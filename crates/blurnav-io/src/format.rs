//! Which format a file is in: told by its content first, its extension second.

use std::fmt;

/// A recording format blurnav reads (and, for some, writes). Its names,
/// extensions and capabilities are its row of [`FORMATS`].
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

/// One row of the format table: everything the crate, the CLI's help and
/// value parsers, and the error messages say about a format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FormatInfo {
    /// The format.
    pub format: Format,
    /// The name [`Format`]'s `Display` prints and `FromStr` accepts.
    pub name: &'static str,
    /// Other spellings `FromStr` accepts (compared without case, `-`, `_`
    /// and spaces).
    pub aliases: &'static [&'static str],
    /// File extensions (lower case, without the dot) this format is stored
    /// under; the first is the one to give a new file. An extension that
    /// several rows list does not tell a read (the content must), and names
    /// the first writable row listing it for a write.
    pub extensions: &'static [&'static str],
    /// One line for help texts.
    pub summary: &'static str,
    /// Decoded by this crate (given [`feature`](Self::feature)).
    pub read: bool,
    /// Encoded by this crate (given [`feature`](Self::feature)).
    pub write: bool,
    /// The cargo feature of blurnav-io that reading and writing need, if any.
    pub feature: Option<&'static str>,
}

impl FormatInfo {
    /// Whether this build has the row's feature.
    pub fn is_built(&self) -> bool {
        match self.feature {
            None => true,
            Some("hdf5") => cfg!(feature = "hdf5"),
            Some(_) => false,
        }
    }
}

/// The format table, in display order. Row order matters where rows share
/// an extension: a writer given only a `.raw` path writes the first
/// writable row listing `raw`, EVT 3.0 (what current Prophesee sensors
/// record).
pub const FORMATS: [FormatInfo; 11] = [
    FormatInfo {
        format: Format::Aedat4,
        name: "aedat4",
        aliases: &["aedat4.0"],
        extensions: &["aedat4"],
        summary: "iniVation AEDAT 4.0 (DV); packets uncompressed, LZ4 or ZSTD",
        read: true,
        write: true,
        feature: None,
    },
    FormatInfo {
        format: Format::Aedat2,
        name: "aedat2",
        aliases: &["aedat2.0", "aedat"],
        extensions: &["aedat", "aedat2"],
        summary: "iniVation/jAER AEDAT 2.0 (DVS128 and DAVIS address layouts)",
        read: true,
        write: false,
        feature: None,
    },
    FormatInfo {
        format: Format::Aedat3,
        name: "aedat3",
        aliases: &["aedat3.1"],
        extensions: &["aedat3"],
        summary: "iniVation AEDAT 3.1 (cAER polarity packets)",
        read: true,
        write: false,
        feature: None,
    },
    FormatInfo {
        format: Format::Evt3,
        name: "evt3",
        aliases: &["evt3.0"],
        extensions: &["raw"],
        summary: "Prophesee EVT 3.0 raw (16-bit words)",
        read: true,
        write: true,
        feature: None,
    },
    FormatInfo {
        format: Format::Evt2,
        name: "evt2",
        aliases: &["evt2.0"],
        extensions: &["raw"],
        summary: "Prophesee EVT 2.0 raw (32-bit words)",
        read: true,
        write: true,
        feature: None,
    },
    FormatInfo {
        format: Format::Evt21,
        name: "evt21",
        aliases: &["evt2.1"],
        extensions: &["raw"],
        summary: "Prophesee EVT 2.1 raw (64-bit words, both word orders)",
        read: true,
        write: false,
        feature: None,
    },
    FormatInfo {
        format: Format::Dat,
        name: "dat",
        aliases: &[],
        extensions: &["dat"],
        summary: "Prophesee DAT (CD / Event2D)",
        read: true,
        write: false,
        feature: None,
    },
    FormatInfo {
        format: Format::Text,
        name: "text",
        aliases: &["txt"],
        extensions: &["txt"],
        summary: "`t x y p` lines, t in seconds (RPG layout)",
        read: true,
        write: true,
        feature: None,
    },
    FormatInfo {
        format: Format::Csv,
        name: "csv",
        aliases: &[],
        extensions: &["csv"],
        summary: "CSV with named columns and a time unit",
        read: true,
        write: true,
        feature: None,
    },
    FormatInfo {
        format: Format::Npy,
        name: "npy",
        aliases: &["numpy"],
        extensions: &["npy"],
        summary: "NumPy structured array, any field order and dtype",
        read: true,
        write: true,
        feature: None,
    },
    FormatInfo {
        format: Format::Hdf5,
        name: "hdf5",
        aliases: &["h5"],
        extensions: &["h5", "hdf5"],
        summary: "HDF5: /events/{x,y,t,p}, /CD/events, /raw_events",
        read: true,
        write: true,
        feature: Some("hdf5"),
    },
];

/// Every format, in the table's order (for help texts and tests).
pub const ALL_FORMATS: [Format; FORMATS.len()] = {
    let mut all = [Format::Text; FORMATS.len()];
    let mut i = 0;
    while i < FORMATS.len() {
        all[i] = FORMATS[i].format;
        i += 1;
    }
    all
};

/// `names` joined with `, ` (for help texts and errors).
pub(crate) fn join_names(rows: impl Iterator<Item = &'static FormatInfo>) -> String {
    rows.map(|r| r.name).collect::<Vec<_>>().join(", ")
}

/// The names of the formats this build reads, comma-separated.
pub fn readable_names() -> String {
    join_names(FORMATS.iter().filter(|r| r.read && r.is_built()))
}

/// The names of the formats this build writes, comma-separated.
pub fn writable_names() -> String {
    join_names(FORMATS.iter().filter(|r| r.write && r.is_built()))
}

impl Format {
    /// This format's row of [`FORMATS`].
    pub fn info(self) -> &'static FormatInfo {
        // Every variant has a row (the `every_format_has_one_row` test).
        FORMATS
            .iter()
            .find(|r| r.format == self)
            .unwrap_or(&FORMATS[0])
    }

    /// The short name accepted by [`FromStr`] and printed by [`Display`](fmt::Display).
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// The usual file extension (without the dot).
    pub fn extension(self) -> &'static str {
        self.info().extensions.first().copied().unwrap_or("")
    }

    /// True when no event this format decodes to can lie before 0 µs: its
    /// time is an unsigned counter widened into `i64` (EVT 2.0, 2.1, 3.0:
    /// a time-high word shifted over the low bits; DAT: a `u32`), so a
    /// caller that stores time unsigned (faery's layout) needs no check.
    /// False where files store signed time (AEDAT, `.npy`, HDF5, text).
    pub fn time_is_unsigned(self) -> bool {
        matches!(
            self,
            Format::Evt2 | Format::Evt21 | Format::Evt3 | Format::Dat
        )
    }

    /// True when this build decodes it.
    pub fn is_readable(self) -> bool {
        let r = self.info();
        r.read && r.is_built()
    }

    /// True when this build encodes it ([`create`](crate::create),
    /// [`WriteOptions`](crate::WriteOptions)).
    pub fn is_writable(self) -> bool {
        let r = self.info();
        r.write && r.is_built()
    }

    /// The format an extension (without the dot, any case) names for
    /// reading: the one row that lists it; `None` when none or several do
    /// (`.raw` is EVT 2.0, 2.1 or 3.0: only the header can tell).
    pub fn from_extension(extension: &str) -> Option<Format> {
        let ext = extension.to_ascii_lowercase();
        let mut rows = FORMATS
            .iter()
            .filter(|r| r.extensions.contains(&ext.as_str()));
        match (rows.next(), rows.next()) {
            (Some(r), None) => Some(r.format),
            _ => None,
        }
    }

    /// Tell the format from the first bytes of a file (a few KiB suffice)
    /// and an optional extension hint (without the dot).
    pub fn detect_bytes(head: &[u8], extension: Option<&str>) -> Option<Format> {
        detect_content(head).or_else(|| Format::from_extension(extension?))
    }
}

/// How many leading bytes [`Format::detect`] reads: enough for any
/// format's magic and a Prophesee `%` header.
pub(crate) const SNIFF_BYTES: usize = 8192;

/// The IOHeader flatbuffer's file identifier, at bytes 4..8 of the
/// buffer: what tells DV's network framing (no magic) from other bytes.
const AEDAT4_IO_HEADER_IDENTIFIER: &[u8; 4] = b"IOHE";

/// Whether `head` opens a DV network stream: the `u32` IOHeader length,
/// then the header, whose identifier `IOHE` sits at byte 8 (a network
/// stream is an AEDAT4 file without the magic and without a data table).
/// Here, not in `aedat4`, so that detection needs nothing above the table.
pub(crate) fn is_aedat4_network_stream(head: &[u8]) -> bool {
    head.get(8..12) == Some(AEDAT4_IO_HEADER_IDENTIFIER.as_slice())
}

fn detect_content(head: &[u8]) -> Option<Format> {
    if head.starts_with(b"#!AER-DAT4") || is_aedat4_network_stream(head) {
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

impl fmt::Display for Format {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_format_has_one_row() {
        for f in ALL_FORMATS {
            assert_eq!(FORMATS.iter().filter(|r| r.format == f).count(), 1, "{f:?}");
            assert_eq!(f.info().format, f);
        }
    }

    #[test]
    fn extensions_follow_the_table() {
        assert_eq!(Format::from_extension("AEDAT"), Some(Format::Aedat2));
        assert_eq!(Format::from_extension("h5"), Some(Format::Hdf5));
        assert_eq!(Format::from_extension("raw"), None, "shared by three rows");
        assert_eq!(Format::for_output("a/b.RAW").ok(), Some(Format::Evt3));
        assert_eq!(Format::for_output("b.txt").ok(), Some(Format::Text));
        assert_eq!(Format::for_output("b.dat").ok(), Some(Format::Dat));
        let err = Format::for_output("b.xyz").expect_err("no row").to_string();
        assert!(err.contains("writable: aedat4, evt3, evt2, text"), "{err}");
        assert!(Format::for_output("b").is_err());
    }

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
