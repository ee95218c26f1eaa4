//! AEDAT4 decoder: packet by packet, buffers reused across packets.

use std::io::{Read, Seek, SeekFrom};

use blurnav_core::EventBuffer;

use super::flatbuf::{self, Buf, PacketEntry};
use super::{Aedat4Compression, MAX_PACKET_BYTES, xml};
use crate::error::{FResult, Fault};
use crate::reader::{Decoder, PacketInput, Source};
use crate::{Format, Metadata};

const MAGIC: &[u8; 14] = b"#!AER-DAT4.0\r\n";

/// Read buffer. A packet wholly inside it is decompressed straight from it
/// (no copy into `payload`); DV's packets are mostly well under 64 KiB
/// compressed, so most are. Larger buffers measured no faster and take
/// more of the L2 cache the packet and the batch columns live in.
const READ_BUFFER_BYTES: usize = 1 << 17;

/// A packet's decompression: codec state and the reused output buffer.
struct Inflater {
    compression: Aedat4Compression,
    /// Decompressed packet: `plain[..plain_len]` (the LZ4 path reuses the
    /// buffer's length; bytes past `plain_len` are stale).
    plain: Vec<u8>,
    plain_len: usize,
    zstd: Option<zstd::bulk::Decompressor<'static>>,
}

struct Aedat4Decoder {
    src: PacketInput,
    /// File offset of the next packet header.
    pos: u64,
    /// Packets end here (data table position, or file length).
    end: u64,
    event_stream: Option<i32>,
    /// Payload bytes copied out of `src` when its buffer does not hold the
    /// whole packet (and for the data table).
    payload: Vec<u8>,
    inflater: Inflater,
    /// Event-stream packets from the data table, by byte offset.
    table: Vec<PacketEntry>,
    window: Option<(i64, i64)>,
    /// Events of the current packet not yet delivered: byte range in `plain`
    /// (after its size prefix) and the packet's payload offset.
    undelivered: std::ops::Range<usize>,
    packet_at: u64,
}

fn truncated(at: u64, what: &str) -> impl Fn(std::io::Error) -> Fault + '_ {
    move |e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            Fault::byte(at, format!("file ends inside the {what}"))
        } else {
            Fault::Io(e)
        }
    }
}

pub(crate) fn open(src: Box<dyn Source>) -> FResult<(Metadata, Box<dyn Decoder>)> {
    let mut src = PacketInput::new(src, READ_BUFFER_BYTES);
    let file_len = src.seek(SeekFrom::End(0))?;
    src.seek(SeekFrom::Start(0))?;
    let mut magic = [0u8; 18];
    src.read_exact(&mut magic)
        .map_err(truncated(0, "AEDAT4 magic and header length"))?;
    if &magic[..14] != MAGIC {
        return Err(Fault::byte(0, "missing the `#!AER-DAT4.0\\r\\n` magic"));
    }
    let hlen = u32::from_le_bytes([magic[14], magic[15], magic[16], magic[17]]) as u64;
    if hlen > file_len - 18 {
        return Err(Fault::byte(
            14,
            format!(
                "IOHeader length {hlen} exceeds the {} bytes left",
                file_len - 18
            ),
        ));
    }
    let mut hbuf = vec![0u8; hlen as usize];
    src.read_exact(&mut hbuf)
        .map_err(truncated(18, "IOHeader"))?;
    let fb = Buf(&hbuf);
    let bad = |r: String| Fault::byte(18, format!("IOHeader: {r}"));
    let root = fb.root(None).map_err(bad)?;
    let code = match fb.field(root, 0).map_err(bad)? {
        Some(p) => fb.u32(p).map_err(bad)? as i32,
        None => 0,
    };
    let compression = Aedat4Compression::from_code(code)
        .ok_or_else(|| Fault::byte(18, format!("IOHeader: unknown compression {code}")))?;
    let table_pos = match fb.field(root, 1).map_err(bad)? {
        Some(p) => fb.i64(p).map_err(bad)?,
        None => -1,
    };
    let info = match fb.field(root, 2).map_err(bad)? {
        Some(p) => fb.string(p).map_err(bad)?.to_string(),
        None => String::new(),
    };
    let streams = xml::streams(&info);
    let ev = streams.iter().find(|s| s.type_identifier == "EVTS");
    let mut meta = Metadata::new(Format::Aedat4);
    if let Some(s) = ev {
        meta.width = s.size_x;
        meta.height = s.size_y;
        meta.camera = s.source.clone();
    }
    meta.header
        .push(("compression".into(), compression.name().into()));
    for s in &streams {
        meta.header
            .push((format!("stream {}", s.id), s.type_identifier.clone()));
    }
    let data_start = 18 + hlen;
    let table_ok = table_pos >= data_start as i64 && (table_pos as u64) < file_len;
    let end = if table_ok { table_pos as u64 } else { file_len };
    let mut dec = Aedat4Decoder {
        src,
        pos: data_start,
        end,
        event_stream: ev.map(|s| s.id),
        payload: Vec::new(),
        inflater: Inflater {
            compression,
            plain: Vec::new(),
            plain_len: 0,
            zstd: None,
        },
        table: Vec::new(),
        window: None,
        undelivered: 0..0,
        packet_at: 0,
    };
    if table_ok {
        // A damaged table only costs the index: the packets themselves are
        // authoritative, so note the fault and read on without it.
        match dec.read_table(table_pos as u64, file_len) {
            Ok(t) => {
                let stream = dec.event_stream;
                dec.table = t
                    .into_iter()
                    .filter(|e| Some(e.stream_id) == stream)
                    .collect();
                meta.event_count =
                    Some(dec.table.iter().map(|e| e.num_elements.max(0) as u64).sum());
            }
            Err(Fault::Byte { offset, reason }) => {
                meta.header.push((
                    "data table".into(),
                    format!("unreadable at byte {offset}: {reason}"),
                ));
            }
            Err(e) => return Err(e),
        }
    }
    dec.src.seek(SeekFrom::Start(data_start))?;
    Ok((meta, Box::new(dec)))
}

impl Aedat4Decoder {
    fn read_table(&mut self, at: u64, file_len: u64) -> FResult<Vec<PacketEntry>> {
        let len = file_len - at;
        if len as usize > MAX_PACKET_BYTES {
            return Err(Fault::byte(
                at,
                format!("data table of {len} bytes is implausibly large"),
            ));
        }
        self.src.seek(SeekFrom::Start(at))?;
        let mut raw = std::mem::take(&mut self.payload);
        raw.resize(len as usize, 0);
        self.src
            .read_exact(&mut raw)
            .map_err(truncated(at, "data table"))?;
        let r = self.inflater.decompress(&raw, at).and_then(|()| {
            let body = size_prefixed(self.inflater.plain())
                .map_err(|r| Fault::byte(at, format!("data table: {r}")))?;
            flatbuf::read_data_table(body).map_err(|r| Fault::byte(at, format!("data table: {r}")))
        });
        self.payload = raw;
        r
    }

    /// `pos`: the payload offset, which is what the table's ByteOffset holds.
    fn skip_by_table(&self, pos: u64) -> bool {
        let Some((t0, t1)) = self.window else {
            return false;
        };
        match self
            .table
            .binary_search_by_key(&(pos as i64), |e| e.byte_offset)
        {
            Ok(i) => self.table[i].t_end < t0 || self.table[i].t_start >= t1,
            Err(_) => false,
        }
    }
}

impl Inflater {
    /// Decompress `raw` (a packet payload at file offset `at`) into `self.plain`.
    fn decompress(&mut self, raw: &[u8], at: u64) -> FResult<()> {
        let limit = MAX_PACKET_BYTES as u64 + 1;
        let lz4 = matches!(
            self.compression,
            Aedat4Compression::Lz4 | Aedat4Compression::Lz4High
        );
        self.plain_len = 0;
        if !lz4 {
            self.plain.clear();
        }
        match self.compression {
            Aedat4Compression::None => self.plain.extend_from_slice(raw),
            Aedat4Compression::Lz4 | Aedat4Compression::Lz4High => {
                let (_, n) = super::lz4::decompress_frame(raw, &mut self.plain, MAX_PACKET_BYTES)
                    .map_err(|e| Fault::byte(at, format!("LZ4 frame: {e}")))?;
                self.plain_len = n;
            }
            Aedat4Compression::Zstd | Aedat4Compression::ZstdHigh => {
                let size = zstd::zstd_safe::get_frame_content_size(raw)
                    .map_err(|_| Fault::byte(at, "not a ZSTD frame"))?;
                match size {
                    Some(n) if n as usize <= MAX_PACKET_BYTES => {
                        if self.zstd.is_none() {
                            self.zstd = Some(zstd::bulk::Decompressor::new().map_err(Fault::Io)?);
                        }
                        self.plain.reserve(n as usize);
                        if let Some(d) = self.zstd.as_mut() {
                            d.decompress_to_buffer(raw, &mut self.plain)
                                .map_err(|e| Fault::byte(at, format!("ZSTD frame: {e}")))?;
                        }
                    }
                    Some(n) => {
                        return Err(Fault::byte(
                            at,
                            format!(
                                "ZSTD frame declares {n} bytes, over the {MAX_PACKET_BYTES}-byte limit"
                            ),
                        ));
                    }
                    None => {
                        let d = zstd::stream::read::Decoder::with_buffer(raw).map_err(Fault::Io)?;
                        d.take(limit)
                            .read_to_end(&mut self.plain)
                            .map_err(|e| Fault::byte(at, format!("ZSTD frame: {e}")))?;
                    }
                }
            }
        }
        if !lz4 {
            self.plain_len = self.plain.len();
        }
        if self.plain_len > MAX_PACKET_BYTES {
            return Err(Fault::byte(
                at,
                format!("packet decompresses to more than {MAX_PACKET_BYTES} bytes"),
            ));
        }
        Ok(())
    }

    /// The decompressed packet.
    fn plain(&self) -> &[u8] {
        &self.plain[..self.plain_len]
    }
}

impl Aedat4Decoder {
    /// Move up to `max` events of the current packet into `out`.
    fn deliver(&mut self, out: &mut EventBuffer, max: usize) -> FResult<()> {
        let r = self.undelivered.clone();
        let n = (r.len() / 16).min(max);
        let end = r.start + 16 * n;
        // DV's 16-byte records: t i64, x i16, y i16, polarity u8, padding.
        // `extend` over exact-size iterators of fixed-size arrays: one
        // reservation per column and loops without bounds or capacity
        // checks (nor the zero-fill of a resize). The sign bits of x and y
        // are checked after, OR-ing the new column entries: a plain
        // reduction vectorizes, where OR-ing inside the x loop made that
        // loop the slowest of the four (split 7 % faster without).
        let (recs, _) = self.inflater.plain[r.start..end].as_chunks::<16>();
        let len = out.len();
        let sign = blurnav_core::simd::dispatch(|| split_records(recs, out));
        if sign & 0x8000 != 0
            && let Some(e) = recs.iter().find(|e| e[9] & 0x80 != 0 || e[11] & 0x80 != 0)
        {
            let t = i64::from_le_bytes([e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7]]);
            let x = i16::from_le_bytes([e[8], e[9]]);
            let y = i16::from_le_bytes([e[10], e[11]]);
            out.t_us.truncate(len);
            out.x.truncate(len);
            out.y.truncate(len);
            out.on.truncate(len);
            self.undelivered = 0..0;
            return Err(Fault::byte(
                self.packet_at,
                format!("event packet: event at t = {t} has negative coordinates ({x}, {y})"),
            ));
        }
        self.undelivered = end..r.end;
        Ok(())
    }
}

/// Append DV's 16-byte event records to `out`'s columns; returns the OR of
/// the new x and y entries (bit 15 set: some coordinate is negative).
#[inline(always)]
fn split_records(recs: &[[u8; 16]], out: &mut EventBuffer) -> u16 {
    let len = out.len();
    out.t_us.extend(
        recs.iter()
            .map(|e| i64::from_le_bytes([e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7]])),
    );
    // x, y and polarity from the record's second 8-byte word: whole-word
    // loads and shifts, where byte-wise assembly costs an insert per byte.
    let w1 =
        |e: &[u8; 16]| u64::from_le_bytes([e[8], e[9], e[10], e[11], e[12], e[13], e[14], e[15]]);
    out.x.extend(recs.iter().map(|e| w1(e) as u16));
    out.y.extend(recs.iter().map(|e| (w1(e) >> 16) as u16));
    out.on.extend(recs.iter().map(|e| (w1(e) >> 32) as u8 != 0));
    let or = |col: &[u16]| col.iter().fold(0u16, |a, &v| a | v);
    or(&out.x[len..]) | or(&out.y[len..])
}

fn size_prefixed(b: &[u8]) -> Result<&[u8], String> {
    let n = b
        .get(..4)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as usize)
        .ok_or("no size prefix")?;
    b.get(4..4 + n).ok_or_else(|| {
        format!(
            "size prefix {n} exceeds the {} bytes decompressed",
            b.len() - 4
        )
    })
}

impl Decoder for Aedat4Decoder {
    fn decode(&mut self, out: &mut EventBuffer, max: usize) -> FResult<bool> {
        let target = out.len() + max;
        while out.len() < target {
            if !self.undelivered.is_empty() {
                self.deliver(out, target - out.len())?;
                continue;
            }
            if self.pos >= self.end {
                return Ok(false);
            }
            let at = self.pos;
            let left = self.end - at;
            if left < 8 {
                return Err(Fault::byte(
                    at,
                    format!("file ends {left} bytes into an 8-byte packet header"),
                ));
            }
            let mut h = [0u8; 8];
            self.src
                .read_exact(&mut h)
                .map_err(truncated(at, "packet header"))?;
            let stream = i32::from_le_bytes([h[0], h[1], h[2], h[3]]);
            let size = i32::from_le_bytes([h[4], h[5], h[6], h[7]]);
            if size < 0 || size as u64 > left - 8 {
                return Err(Fault::byte(
                    at + 4,
                    format!(
                        "packet of stream {stream} declares {size} bytes but {} remain",
                        left - 8
                    ),
                ));
            }
            self.pos = at + 8 + size as u64;
            if Some(stream) != self.event_stream || self.skip_by_table(at + 8) {
                self.src.seek_relative(i64::from(size))?;
                continue;
            }
            let size = size as usize;
            if self.src.buffer().is_empty() {
                self.src.fill_buf()?;
            }
            if let Some(raw) = self.src.buffer().get(..size) {
                // The whole payload is in the read buffer: no copy.
                let r = self.inflater.decompress(raw, at + 8);
                self.src.consume(size);
                r?;
            } else {
                let mut raw = std::mem::take(&mut self.payload);
                raw.resize(size, 0);
                let r = self
                    .src
                    .read_exact(&mut raw)
                    .map_err(truncated(at + 8, "packet payload"));
                let r = r.and_then(|()| self.inflater.decompress(&raw, at + 8));
                self.payload = raw;
                r?;
            }
            let bad = |r: String| Fault::byte(at + 8, format!("event packet: {r}"));
            let body = size_prefixed(self.inflater.plain()).map_err(bad)?;
            let fb = Buf(body);
            let root = fb.root(Some(b"EVTS")).map_err(bad)?;
            let Some(field) = fb.field(root, 0).map_err(bad)? else {
                continue;
            };
            let (start, n) = fb.vector(field, 16).map_err(bad)?;
            // Positions in `plain` (the body starts after the 4-byte prefix).
            self.undelivered = 4 + start..4 + start + 16 * n;
            self.packet_at = at + 8;
        }
        Ok(true)
    }

    fn restrict_time(&mut self, t0_us: i64, t1_us: i64) -> FResult<()> {
        self.window = Some((t0_us, t1_us));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::{Aedat4Compression, EventReader, Format, Metadata};
    use blurnav_core::{Event, EventBuffer};

    #[test]
    fn negative_coordinate_is_an_error_naming_the_packet_and_delivers_nothing_of_it() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("neg.aedat4");
        let mut ev = EventBuffer::new();
        for i in 0..3 {
            ev.push(Event {
                t_us: 0x1111_2222_3300 + i,
                x: 5,
                y: 6,
                on: true,
            });
        }
        let meta = Metadata::new(Format::Aedat4).with_resolution(64, 64);
        let mut w =
            crate::create_aedat4_writer(&path, &meta, Aedat4Compression::None).expect("writer");
        w.write_batch(&ev).expect("write");
        w.finish().expect("finish");
        let mut bytes = std::fs::read(&path).expect("read");
        let t1 = (0x1111_2222_3301i64).to_le_bytes();
        let at = bytes
            .windows(8)
            .position(|b| b == t1)
            .expect("second record");
        bytes[at + 11] = 0x80; // y's sign bit
        let mut r =
            EventReader::from_bytes(bytes, None, std::path::Path::new("neg.aedat4")).expect("open");
        let mut b = EventBuffer::new();
        let msg = r.next_batch(&mut b).expect_err("negative y").to_string();
        assert!(msg.contains("neg.aedat4: byte "), "{msg}");
        assert!(msg.contains("negative coordinates (5, -32762)"), "{msg}");
        assert!(b.is_empty());
    }
}
