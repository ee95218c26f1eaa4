//! AEDAT4 decoder: packet by packet, buffers reused across packets.

use std::io::Read;

use blurnav_core::EventBuffer;

use super::flatbuf::{self, PacketEntry};
use super::{Aedat4Compression, MAX_PACKET_BYTES, xml};
use crate::error::{FResult, Fault};
use crate::format::is_aedat4_network_stream;
use crate::output::{Output, PackedOut};
use crate::reader::Decoder;
use crate::source::{PacketInput, Source};
use crate::{Format, Metadata, PackedEvent};

/// What a file opens with: the magic, then the IOHeader's `u32` length.
pub(crate) const MAGIC: &[u8; 14] = b"#!AER-DAT4.0\r\n";
pub(crate) const PREAMBLE_BYTES: u64 = MAGIC.len() as u64 + 4;

/// Each packet: `i32 stream id, i32 payload size`.
const PACKET_HEADER_BYTES: u64 = 8;

/// `end` of a stream: no known length, the stream's end ends the packets.
const UNBOUNDED: u64 = u64::MAX;

/// A packet's flatbuffer starts with its `u32` length.
const SIZE_PREFIX_BYTES: usize = 4;

/// Bytes of one DV event record: `t i64, x i16, y i16, polarity u8`, padding.
const EVENT_RECORD_BYTES: usize = 16;

/// Read buffer. A packet wholly inside it is decompressed straight from it
/// (no copy into `payload`); DV's packets are mostly well under 64 KiB
/// compressed, so most are, and a larger buffer would take more of the L2
/// cache the packet and the batch columns live in.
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

/// The packet loop. It reads its source forward and needs random access
/// only for the data table and seeking, so the same loop serves a stream
/// of packets (DV's network output) once its header is read.
struct Aedat4Decoder {
    src: PacketInput,
    /// File offset of the next packet header.
    pos: u64,
    /// Packets end here (data table position, file length, or for a
    /// stream `u64::MAX`: the stream's end ends them).
    end: u64,
    event_stream: Option<i32>,
    /// Payload bytes copied out of `src` when its buffer does not hold the
    /// whole packet (and for the data table).
    payload: Vec<u8>,
    inflater: Inflater,
    /// Event-stream packets from the data table, in file order.
    table: Vec<PacketEntry>,
    /// The data table was read (a file without one, or with a damaged
    /// one, is still read, without an index).
    indexed: bool,
    window: Option<(i64, i64)>,
    /// Events of the current packet not yet delivered: byte range in
    /// `plain` (after its size prefix).
    undelivered: std::ops::Range<usize>,
    /// Skip packets whose payload does not decode instead of failing.
    skip_bad_packets: bool,
    /// The faults of the packets skipped, not yet taken (at most
    /// [`MAX_KEPT_FAULTS`]; `skipped_dropped` counts the rest).
    skipped: Vec<Fault>,
    skipped_dropped: u64,
    /// A packet located so far held an event before 0 µs.
    negative_time_seen: bool,
}

/// Skipped-packet faults kept between two takes: a flood of bad packets
/// costs a counter, not memory.
const MAX_KEPT_FAULTS: usize = 64;

fn truncated(at: u64, what: &str) -> impl Fn(std::io::Error) -> Fault + '_ {
    move |e| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            Fault::byte(at, format!("file ends inside the {what}"))
        } else {
            Fault::Io(e)
        }
    }
}

/// The IOHeader's fields.
struct IoHeader {
    compression: Aedat4Compression,
    /// File offset of the data table, or -1 (none).
    data_table_position: i64,
    info: String,
}

/// Bytes of the IOHeader's own start (root offset, identifier) that a
/// network stream's first 14 bytes hold after its `u32` length.
const HEADER_BYTES_IN_PREAMBLE: u64 = MAGIC.len() as u64 - 4;

/// Read the magic (a file) or nothing (DV's network framing, which starts
/// with the length) and the IOHeader; returns it and the offset of the
/// first packet. `file_len` bounds the header's declared length.
fn read_file_header(src: &mut PacketInput, file_len: Option<u64>) -> FResult<(IoHeader, u64)> {
    let mut preamble = [0u8; MAGIC.len()];
    src.read_exact(&mut preamble)
        .map_err(truncated(0, "AEDAT4 magic and header length"))?;
    let (hlen, have, len_at) = if &preamble == MAGIC {
        let mut len = [0u8; 4];
        src.read_exact(&mut len)
            .map_err(truncated(MAGIC.len() as u64, "AEDAT4 header length"))?;
        (u64::from(u32::from_le_bytes(len)), 0, MAGIC.len() as u64)
    } else if is_aedat4_network_stream(&preamble) {
        let len = [preamble[0], preamble[1], preamble[2], preamble[3]];
        (
            u64::from(u32::from_le_bytes(len)),
            HEADER_BYTES_IN_PREAMBLE,
            0,
        )
    } else {
        return Err(Fault::byte(
            0,
            "missing the `#!AER-DAT4.0\\r\\n` magic (nor is it a DV network stream's IOHeader)",
        ));
    };
    let start = len_at + 4;
    let left = file_len.map_or(MAX_PACKET_BYTES as u64, |n| n - start);
    if hlen > left || hlen < have {
        return Err(Fault::byte(
            len_at,
            format!("IOHeader length {hlen} exceeds the {left} bytes left"),
        ));
    }
    let mut hbuf = vec![0u8; hlen as usize];
    hbuf[..have as usize].copy_from_slice(&preamble[4..4 + have as usize]);
    src.read_exact(&mut hbuf[have as usize..])
        .map_err(truncated(start, "IOHeader"))?;
    let header =
        parse_io_header(&hbuf).map_err(|r| Fault::byte(start, format!("IOHeader: {r}")))?;
    Ok((header, start + hlen))
}

fn parse_io_header(buf: &[u8]) -> Result<IoHeader, String> {
    let (code, data_table_position, info) = flatbuf::read_io_header(buf)?;
    let compression =
        Aedat4Compression::from_code(code).ok_or_else(|| format!("unknown compression {code}"))?;
    Ok(IoHeader {
        compression,
        data_table_position,
        info: info.to_string(),
    })
}

/// What the info node says about the recording.
fn metadata_from_info(compression: Aedat4Compression, streams: &[xml::StreamInfo]) -> Metadata {
    let mut meta = Metadata::new(Format::Aedat4);
    if let Some(s) = streams.iter().find(|s| s.type_identifier == "EVTS") {
        meta.width = s.size_x;
        meta.height = s.size_y;
        meta.camera = s.source.clone();
        if let Some(source) = &s.source {
            (meta.camera_model, meta.camera_serial) = crate::meta::split_model_serial(source);
        }
    }
    meta.header
        .push(("compression".into(), compression.name().into()));
    for s in streams {
        meta.header
            .push((format!("stream {}", s.id), s.type_identifier.clone()));
    }
    meta
}

pub(crate) fn open(src: Box<dyn Source>) -> FResult<(Metadata, Box<dyn Decoder>)> {
    let mut src = PacketInput::new(src, READ_BUFFER_BYTES);
    let file_len = src.len()?;
    let (header, data_start) = read_file_header(&mut src, file_len)?;
    let streams = xml::streams(&header.info);
    let mut meta = metadata_from_info(header.compression, &streams);
    // The IOHeader says where the packets end (the data table) even when
    // the length is unknown (a recording piped in); a live stream has no
    // table (-1) and ends when the stream does.
    let table_pos = u64::try_from(header.data_table_position)
        .ok()
        .filter(|&p| p >= data_start && file_len.is_none_or(|len| p < len));
    let mut dec = Aedat4Decoder {
        src,
        pos: data_start,
        end: table_pos.or(file_len).unwrap_or(UNBOUNDED),
        event_stream: streams
            .iter()
            .find(|s| s.type_identifier == "EVTS")
            .map(|s| s.id),
        payload: Vec::new(),
        inflater: Inflater {
            compression: header.compression,
            plain: Vec::new(),
            plain_len: 0,
            zstd: None,
        },
        table: Vec::new(),
        indexed: false,
        window: None,
        undelivered: 0..0,
        negative_time_seen: false,
        skip_bad_packets: false,
        skipped: Vec::new(),
        skipped_dropped: 0,
    };
    if let (Some(at), Some(len)) = (table_pos, file_len) {
        dec.load_table(at, len, &mut meta)?;
        dec.src
            .seek_to(data_start, "reading the AEDAT4 data table")?;
    }
    Ok((meta, Box::new(dec)))
}

impl Aedat4Decoder {
    /// Read the data table into `self.table`, and the event count it
    /// gives into `meta`. A damaged table only costs the index: the packets
    /// themselves are authoritative, so the fault is noted in `meta`'s
    /// header and reading goes on without it.
    fn load_table(&mut self, at: u64, file_len: u64, meta: &mut Metadata) -> FResult<()> {
        match self.read_table(at, file_len) {
            Ok(t) => {
                let stream = self.event_stream;
                self.table = t
                    .into_iter()
                    .filter(|e| Some(e.stream_id) == stream)
                    .collect();
                self.indexed = true;
                meta.event_count = Some(
                    self.table
                        .iter()
                        .map(|e| e.num_elements.max(0) as u64)
                        .sum(),
                );
                Ok(())
            }
            Err(Fault::Byte { offset, reason }) => {
                meta.header.push((
                    "data table".into(),
                    format!("unreadable at byte {offset}: {reason}"),
                ));
                Ok(())
            }
            Err(e) => Err(e),
        }
    }

    fn read_table(&mut self, at: u64, file_len: u64) -> FResult<Vec<PacketEntry>> {
        let len = file_len - at;
        if len as usize > MAX_PACKET_BYTES {
            return Err(Fault::byte(
                at,
                format!("data table of {len} bytes is implausibly large"),
            ));
        }
        self.src.seek_to(at, "reading the AEDAT4 data table")?;
        let mut raw = std::mem::take(&mut self.payload);
        raw.resize(len as usize, 0);
        self.src
            .read_exact(&mut raw)
            .map_err(truncated(at, "data table"))?;
        let r = self.inflater.decompress(&raw, at).and_then(|()| {
            let prefixed = size_prefixed(self.inflater.plain())
                .map_err(|r| Fault::byte(at, format!("data table: {r}")))?;
            flatbuf::read_data_table(prefixed)
                .map_err(|r| Fault::byte(at, format!("data table: {r}")))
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

    /// Continue at the first indexed event packet (in file order) whose
    /// events reach `t_us`; packets before it end earlier, so nothing the
    /// caller wants is passed over. With no such packet: the end.
    fn seek_to_packet_reaching(&mut self, t_us: i64) -> FResult<()> {
        self.undelivered = 0..0;
        let next = self
            .table
            .iter()
            .find(|e| e.t_end >= t_us)
            .and_then(|e| u64::try_from(e.byte_offset).ok())
            .and_then(|payload| payload.checked_sub(PACKET_HEADER_BYTES));
        self.pos = match next {
            Some(header) if header < self.end => header,
            _ => self.end,
        };
        if self.pos < self.end {
            self.src
                .seek_to(self.pos, "seeking by the AEDAT4 data table")?;
        }
        Ok(())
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
    fn deliver<O: DvOutput>(&mut self, out: &mut O, max: usize) {
        let r = self.undelivered.clone();
        let n = (r.len() / EVENT_RECORD_BYTES).min(max);
        let end = r.start + EVENT_RECORD_BYTES * n;
        let (recs, _) = self.inflater.plain[r.start..end].as_chunks::<EVENT_RECORD_BYTES>();
        out.append_dv(recs);
        self.undelivered = end..r.end;
    }
}

/// What one pass over a packet's event records finds: the fault of the
/// first record with a negative coordinate, if any (the whole packet is
/// checked before any of it is delivered, so how it is split into batches
/// never changes what comes out), and whether any record's time is before
/// 0 µs. One OR over the records (a reduction that vectorizes) finds
/// whether there is either; only then are they searched.
fn check_records(records: &[u8]) -> (Option<String>, bool) {
    let (recs, _) = records.as_chunks::<EVENT_RECORD_BYTES>();
    let word = |e: &[u8; EVENT_RECORD_BYTES], at: usize| {
        u64::from_le_bytes([
            e[at],
            e[at + 1],
            e[at + 2],
            e[at + 3],
            e[at + 4],
            e[at + 5],
            e[at + 6],
            e[at + 7],
        ])
    };
    // `inline(always)`: the body reaches the AVX2 copy only when inlined.
    let (or_t, or_w1) = blurnav_core::simd::dispatch(
        #[inline(always)]
        || {
            recs.iter()
                .fold((0u64, 0u64), |(t, w1), e| (t | word(e, 0), w1 | word(e, 8)))
        },
    );
    let negative_time = or_t >> 63 != 0;
    // Bits 15 and 31 of the records' second words: the signs of x and y.
    if or_w1 & 0x8000_8000 == 0 {
        return (None, negative_time);
    }
    let Some(e) = recs.iter().find(|e| e[9] & 0x80 != 0 || e[11] & 0x80 != 0) else {
        return (None, negative_time);
    };
    let t = word(e, 0) as i64;
    let x = i16::from_le_bytes([e[8], e[9]]);
    let y = i16::from_le_bytes([e[10], e[11]]);
    let fault = format!("event at t = {t} has negative coordinates ({x}, {y})");
    (Some(fault), negative_time)
}

/// An output DV's 16-byte event records (`t i64, x i16, y i16, polarity
/// u8`, padding) are appended to, whole.
trait DvOutput: Output {
    /// Append `recs` (their coordinates checked non-negative).
    fn append_dv(&mut self, recs: &[[u8; EVENT_RECORD_BYTES]]);
}

impl DvOutput for EventBuffer {
    fn append_dv(&mut self, recs: &[[u8; EVENT_RECORD_BYTES]]) {
        // `extend` over exact-size iterators of fixed-size arrays: one
        // reservation per column and loops without bounds or capacity
        // checks (nor the zero-fill of a resize). `inline(always)` on the
        // closure: its body reaches the AVX2 copy only when inlined into
        // it, which the inliner does not promise for a closure this size.
        blurnav_core::simd::dispatch(
            #[inline(always)]
            || split_records(recs, self),
        )
    }
}

impl DvOutput for PackedOut<'_> {
    fn append_dv(&mut self, recs: &[[u8; EVENT_RECORD_BYTES]]) {
        let dst = self.tail(recs.len());
        blurnav_core::simd::dispatch(
            #[inline(always)]
            || pack_records(recs, dst),
        )
    }
}

/// DV's records as packed ones: a packed record is a DV record's first 13
/// bytes, with the polarity byte made 0 or 1.
#[inline(always)]
fn pack_records(recs: &[[u8; EVENT_RECORD_BYTES]], dst: &mut [PackedEvent]) {
    for (d, e) in dst.iter_mut().zip(recs) {
        let t = i64::from_le_bytes([e[0], e[1], e[2], e[3], e[4], e[5], e[6], e[7]]);
        let w1 = u64::from_le_bytes([e[8], e[9], e[10], e[11], e[12], e[13], e[14], e[15]]);
        *d = PackedEvent::new(t, w1 as u16, (w1 >> 16) as u16, (w1 >> 32) as u8 != 0);
    }
}

/// Append DV's 16-byte event records to `out`'s columns.
#[inline(always)]
fn split_records(recs: &[[u8; EVENT_RECORD_BYTES]], out: &mut EventBuffer) {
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
}

/// The size-prefixed flatbuffer at the start of `b` (prefix included),
/// its declared size checked against the bytes decompressed.
fn size_prefixed(b: &[u8]) -> Result<&[u8], String> {
    let n = b
        .get(..SIZE_PREFIX_BYTES)
        .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as usize)
        .ok_or("no size prefix")?;
    b.get(..SIZE_PREFIX_BYTES + n).ok_or_else(|| {
        format!(
            "size prefix {n} exceeds the {} bytes decompressed",
            b.len() - SIZE_PREFIX_BYTES
        )
    })
}

impl Aedat4Decoder {
    /// Read the next packet's header: its stream id and payload size, with
    /// `self.pos` moved past the payload. `None` at the end of the packets.
    fn next_packet_header(&mut self) -> FResult<Option<(i32, usize)>> {
        if self.pos >= self.end {
            return Ok(None);
        }
        let at = self.pos;
        let left = self.end - at;
        if self.end == UNBOUNDED {
            // A stream: its end, at a packet boundary, ends the packets.
            self.src.fill_buf()?;
            if self.src.buffer().is_empty() {
                return Ok(None);
            }
        } else if left < PACKET_HEADER_BYTES {
            return Err(Fault::byte(
                at,
                format!("file ends {left} bytes into an {PACKET_HEADER_BYTES}-byte packet header"),
            ));
        }
        let mut h = [0u8; PACKET_HEADER_BYTES as usize];
        self.src
            .read_exact(&mut h)
            .map_err(truncated(at, "packet header"))?;
        let stream = i32::from_le_bytes([h[0], h[1], h[2], h[3]]);
        let size = i32::from_le_bytes([h[4], h[5], h[6], h[7]]);
        let room = left - PACKET_HEADER_BYTES;
        if size < 0 || size as u64 > room {
            return Err(Fault::byte(
                at + 4,
                format!("packet of stream {stream} declares {size} bytes but {room} remain"),
            ));
        }
        if size as usize > MAX_PACKET_BYTES {
            return Err(Fault::byte(
                at + 4,
                format!(
                    "packet of stream {stream} declares {size} bytes, over the \
                     {MAX_PACKET_BYTES}-byte limit"
                ),
            ));
        }
        self.pos = at + PACKET_HEADER_BYTES + size as u64;
        Ok(Some((stream, size as usize)))
    }

    /// Decompress the `size`-byte payload at file offset `at` into the
    /// inflater: straight from the read buffer when it holds it whole,
    /// else through `payload`.
    fn inflate_payload(&mut self, at: u64, size: usize) -> FResult<()> {
        if self.src.buffer().is_empty() {
            self.src.fill_buf()?;
        }
        if let Some(raw) = self.src.buffer().get(..size) {
            let r = self.inflater.decompress(raw, at);
            self.src.consume(size);
            return r;
        }
        let mut raw = std::mem::take(&mut self.payload);
        raw.resize(size, 0);
        let r = self
            .src
            .read_exact(&mut raw)
            .map_err(truncated(at, "packet payload"));
        let r = r.and_then(|()| self.inflater.decompress(&raw, at));
        self.payload = raw;
        r
    }

    /// Point `undelivered` at the event records of the inflated packet
    /// (payload at file offset `at`).
    fn locate_events(&mut self, at: u64) -> FResult<()> {
        let bad = |r: String| Fault::byte(at, format!("event packet: {r}"));
        let prefixed = size_prefixed(self.inflater.plain()).map_err(bad)?;
        if let Some(records) = flatbuf::event_records(prefixed).map_err(bad)? {
            // `prefixed` starts at `plain[0]`: the range indexes `plain`.
            let (fault, negative_time) = check_records(&self.inflater.plain[records.clone()]);
            if let Some(r) = fault {
                return Err(bad(r));
            }
            self.negative_time_seen |= negative_time;
            self.undelivered = records;
        }
        Ok(())
    }
}

impl Aedat4Decoder {
    /// A packet's payload fault: kept and passed over when skipping bad
    /// packets (the packet framing is intact: the payload was consumed
    /// whole), else returned. I/O faults always end the reader.
    fn skip_or_fail(&mut self, r: FResult<()>) -> FResult<()> {
        match r {
            Err(f @ Fault::Byte { .. }) if self.skip_bad_packets => {
                self.undelivered = 0..0;
                if self.skipped.len() < MAX_KEPT_FAULTS {
                    self.skipped.push(f);
                } else {
                    self.skipped_dropped += 1;
                }
                Ok(())
            }
            r => r,
        }
    }
}

impl Decoder for Aedat4Decoder {
    crate::reader::decode_both_outputs!();

    fn skip_bad_packets(&mut self, on: bool) {
        self.skip_bad_packets = on;
    }

    fn take_skipped(&mut self, into: &mut Vec<Fault>) -> u64 {
        into.append(&mut self.skipped);
        std::mem::take(&mut self.skipped_dropped)
    }

    fn restrict_time(&mut self, t0_us: i64, t1_us: i64) -> FResult<()> {
        self.window = Some((t0_us, t1_us));
        if self.indexed {
            self.seek_to_packet_reaching(t0_us)?;
        }
        Ok(())
    }

    fn has_time_index(&self) -> bool {
        self.indexed
    }

    fn times_known_nonnegative(&self) -> bool {
        !self.negative_time_seen
    }

    fn drained(&self) -> bool {
        self.end == UNBOUNDED && self.undelivered.is_empty() && self.src.buffer().is_empty()
    }

    fn seek_to_time_us(&mut self, t_us: i64) -> FResult<()> {
        self.seek_to_packet_reaching(t_us)
    }
}

impl Aedat4Decoder {
    /// The packet loop, for either output: exactly up to `max` events (a
    /// packet's events are delivered across calls).
    fn decode_to<O: DvOutput>(&mut self, out: &mut O, max: usize) -> FResult<bool> {
        let start = out.len();
        let target = start + max;
        while out.len() < target {
            if !self.undelivered.is_empty() {
                self.deliver(out, target - out.len());
                continue;
            }
            if out.len() > start && self.drained() {
                // A live stream: deliver what has arrived rather than wait
                // for the next packet.
                return Ok(true);
            }
            let header_at = self.pos;
            let Some((stream, size)) = self.next_packet_header()? else {
                return Ok(false);
            };
            let at = header_at + PACKET_HEADER_BYTES;
            if Some(stream) != self.event_stream || self.skip_by_table(at) {
                self.src.skip(size as u64)?;
                continue;
            }
            let r = self
                .inflate_payload(at, size)
                .and_then(|()| self.locate_events(at));
            self.skip_or_fail(r)?;
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use crate::{Aedat4Compression, Format, Metadata};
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
        let mut w = crate::WriteOptions::new()
            .compression(Aedat4Compression::None)
            .metadata(&meta)
            .create(&path)
            .expect("writer");
        w.write_batch(&ev).expect("write");
        w.finish().expect("finish");
        let mut bytes = std::fs::read(&path).expect("read");
        let t1 = (0x1111_2222_3301i64).to_le_bytes();
        let at = bytes
            .windows(8)
            .position(|b| b == t1)
            .expect("second record");
        bytes[at + 11] = 0x80; // y's sign bit
        let mut r = crate::OpenOptions::new()
            .open_bytes(bytes, std::path::Path::new("neg.aedat4"))
            .expect("open");
        let mut b = EventBuffer::new();
        let msg = r.next_batch(&mut b).expect_err("negative y").to_string();
        assert!(msg.contains("neg.aedat4: byte "), "{msg}");
        assert!(msg.contains("negative coordinates (5, -32762)"), "{msg}");
        assert!(b.is_empty());
    }
}
