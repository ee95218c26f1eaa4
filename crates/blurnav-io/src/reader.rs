//! The streaming reader: a format's decoder behind one batch interface.

use std::io::{Read, Seek};
use std::path::{Path, PathBuf};

use blurnav_core::EventBuffer;

use crate::error::{FResult, Fault};
use crate::{Format, IoError, Metadata};

/// A byte source a decoder can read and seek (a file, or bytes in memory).
///
/// Bytes in memory (`std::io::Cursor` over a `Vec<u8>` or an `Arc<[u8]>`,
/// as [`EventReader::from_bytes`] makes) are recognised, and decoders that
/// can read their packets in place do so without copying them.
pub trait Source: Read + Seek + Send + std::any::Any {}
impl<T: Read + Seek + Send + 'static> Source for T {}

/// A [`Source`] for a packet decoder: buffered when it is a stream (file),
/// read in place when its bytes are already in memory. Both give the same
/// bytes; the in-memory kind just never copies them into a read buffer.
pub(crate) enum PacketInput {
    Buffered(std::io::BufReader<Box<dyn Source>>),
    Vec(std::io::Cursor<Vec<u8>>),
    Shared(std::io::Cursor<std::sync::Arc<[u8]>>),
}

/// The unread rest of an in-memory cursor.
fn rest<T: AsRef<[u8]>>(c: &std::io::Cursor<T>) -> &[u8] {
    let d = c.get_ref().as_ref();
    d.get(c.position().min(d.len() as u64) as usize..)
        .unwrap_or_default()
}

impl PacketInput {
    /// `src` in memory as it is, or behind a read buffer of `capacity` bytes.
    pub fn new(mut src: Box<dyn Source>, capacity: usize) -> Self {
        use std::io::Cursor;
        use std::sync::Arc;
        // (Taking the cursor out leaves an empty one in the box, dropped.)
        let any = &mut *src as &mut dyn std::any::Any;
        if let Some(c) = any.downcast_mut::<Cursor<Vec<u8>>>() {
            return PacketInput::Vec(std::mem::take(c));
        }
        if let Some(c) = any.downcast_mut::<Cursor<Arc<[u8]>>>() {
            return PacketInput::Shared(std::mem::take(c));
        }
        PacketInput::Buffered(std::io::BufReader::with_capacity(capacity, src))
    }

    /// The bytes available without reading (see [`Self::fill_buf`]).
    pub fn buffer(&self) -> &[u8] {
        match self {
            PacketInput::Buffered(b) => b.buffer(),
            PacketInput::Vec(c) => rest(c),
            PacketInput::Shared(c) => rest(c),
        }
    }

    /// Refill the read buffer if it is empty (in memory: nothing to do).
    pub fn fill_buf(&mut self) -> std::io::Result<()> {
        use std::io::BufRead;
        match self {
            PacketInput::Buffered(b) => b.fill_buf().map(|_| ()),
            PacketInput::Vec(_) | PacketInput::Shared(_) => Ok(()),
        }
    }

    /// Mark `n` bytes of [`Self::buffer`] as read.
    pub fn consume(&mut self, n: usize) {
        use std::io::BufRead;
        match self {
            PacketInput::Buffered(b) => b.consume(n),
            PacketInput::Vec(c) => c.consume(n),
            PacketInput::Shared(c) => c.consume(n),
        }
    }

    /// Skip `n` bytes forward (or back), keeping the buffer where it can.
    pub fn seek_relative(&mut self, n: i64) -> std::io::Result<()> {
        match self {
            PacketInput::Buffered(b) => b.seek_relative(n),
            PacketInput::Vec(c) => c.seek(std::io::SeekFrom::Current(n)).map(|_| ()),
            PacketInput::Shared(c) => c.seek(std::io::SeekFrom::Current(n)).map(|_| ()),
        }
    }
}

impl Read for PacketInput {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            PacketInput::Buffered(b) => b.read(buf),
            PacketInput::Vec(c) => c.read(buf),
            PacketInput::Shared(c) => c.read(buf),
        }
    }

    fn read_exact(&mut self, buf: &mut [u8]) -> std::io::Result<()> {
        match self {
            PacketInput::Buffered(b) => b.read_exact(buf),
            PacketInput::Vec(c) => c.read_exact(buf),
            PacketInput::Shared(c) => c.read_exact(buf),
        }
    }
}

impl Seek for PacketInput {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match self {
            PacketInput::Buffered(b) => b.seek(pos),
            PacketInput::Vec(c) => c.seek(pos),
            PacketInput::Shared(c) => c.seek(pos),
        }
    }
}

/// One format's decoder: an explicit state machine over a [`Source`] that
/// appends events to the caller's buffer.
pub(crate) trait Decoder: Send {
    /// Append events to `out`, stopping soon after `max` were appended (a
    /// word or packet is never split, so a few more may come). Returns
    /// `Ok(false)` once the stream is exhausted.
    fn decode(&mut self, out: &mut EventBuffer, max: usize) -> FResult<bool>;

    /// A hint that only events with `t0_us <= t < t1_us` are wanted; a
    /// decoder that can skip (AEDAT4 data table) does so. Events outside
    /// may still come; the reader filters them.
    fn restrict_time(&mut self, _t0_us: i64, _t1_us: i64) -> FResult<()> {
        Ok(())
    }
}

/// Default number of events per batch: 16 Ki events (208 KiB of columns)
/// keep the batch, the read buffer and a decoded packet inside a core's L2
/// cache; 64 Ki decoded EVT 2.0/3.0 5–15 % slower in `benches/decode.rs`.
pub const DEFAULT_BATCH_EVENTS: usize = 1 << 14;

/// A streaming reader of one recording: the header's [`Metadata`] and the
/// events in batches, in file order, with memory bounded by the batch size
/// and the format's packet size whatever the file size.
///
/// ```no_run
/// # fn main() -> Result<(), blurnav_io::IoError> {
/// let mut reader = blurnav_io::open(std::path::Path::new("rec.aedat4"), None)?;
/// let mut batch = blurnav_core::EventBuffer::new();
/// while reader.next_batch(&mut batch)? {
///     println!("{} events from t = {} µs", batch.len(), batch.t_us[0]);
/// }
/// # Ok(()) }
/// ```
pub struct EventReader {
    path: PathBuf,
    meta: Metadata,
    decoder: Box<dyn Decoder>,
    batch_events: usize,
    window: Option<(i64, i64)>,
    done: bool,
}

impl std::fmt::Debug for EventReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventReader")
            .field("path", &self.path)
            .field("meta", &self.meta)
            .field("batch_events", &self.batch_events)
            .field("window", &self.window)
            .field("done", &self.done)
            .finish_non_exhaustive()
    }
}

impl EventReader {
    /// Decode from any byte source; `name` is used in error messages only.
    /// With `format` `None` the first bytes are sniffed (and `name`'s
    /// extension used as a hint).
    pub fn from_source(
        mut source: Box<dyn Source>,
        format: Option<Format>,
        name: &Path,
    ) -> Result<EventReader, IoError> {
        let format = match format {
            Some(f) => f,
            None => sniff(&mut source, name)?,
        };
        let (meta, decoder) = crate::decoder_for(format, source).map_err(|f| f.at(name))?;
        Ok(EventReader {
            path: name.to_path_buf(),
            meta,
            decoder,
            batch_events: DEFAULT_BATCH_EVENTS,
            window: None,
            done: false,
        })
    }

    /// Decode a file already in memory. Decoders that can read in place
    /// do (AEDAT4 decompresses its packets straight from `bytes`); the
    /// results are those of the same bytes read as a stream.
    pub fn from_bytes(
        bytes: Vec<u8>,
        format: Option<Format>,
        name: &Path,
    ) -> Result<EventReader, IoError> {
        EventReader::from_source(Box::new(std::io::Cursor::new(bytes)), format, name)
    }

    /// The header's facts.
    pub fn metadata(&self) -> &Metadata {
        &self.meta
    }

    /// The file (or name) being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Events per batch (default [`DEFAULT_BATCH_EVENTS`]); at least 1. A
    /// vector word is never split, so a batch may hold up to 31 more
    /// (EVT 2.1 masks; 11 for EVT 3.0).
    pub fn set_batch_events(&mut self, n: usize) {
        self.batch_events = n.max(1);
    }

    /// Only deliver events with `t0_us <= t < t1_us` from now on. Where the
    /// format indexes time (AEDAT4 with a data table) packets wholly outside
    /// are skipped without decoding.
    pub fn set_time_window(&mut self, t0_us: i64, t1_us: i64) -> Result<(), IoError> {
        self.window = Some((t0_us, t1_us));
        self.decoder
            .restrict_time(t0_us, t1_us)
            .map_err(|f| f.at(&self.path))
    }

    /// Builder form of [`set_time_window`](Self::set_time_window).
    pub fn with_time_window(mut self, t0_us: i64, t1_us: i64) -> Result<Self, IoError> {
        self.set_time_window(t0_us, t1_us)?;
        Ok(self)
    }

    /// Replace `out`'s contents with the next batch (keeping its
    /// allocations). Returns `Ok(false)`, with `out` empty, at the end.
    /// After an error the reader is finished.
    pub fn next_batch(&mut self, out: &mut EventBuffer) -> Result<bool, IoError> {
        out.clear();
        while !self.done && out.len() < self.batch_events {
            let before = out.len();
            let want = self.batch_events - before;
            match self.decoder.decode(out, want) {
                Ok(more) => self.done = !more,
                Err(fault) => {
                    self.done = true;
                    return Err(fault.at(&self.path));
                }
            }
            if let Some((t0, t1)) = self.window {
                retain_window(out, before, t0, t1);
            }
        }
        Ok(!out.is_empty())
    }

    /// Read everything left into one buffer.
    pub fn read_to_end(&mut self, out: &mut EventBuffer) -> Result<(), IoError> {
        let mut batch = EventBuffer::new();
        while self.next_batch(&mut batch)? {
            out.extend_from(&batch);
        }
        Ok(())
    }
}

/// Owned batches, for `for batch in reader { … }`; each batch is a new
/// buffer (use [`EventReader::next_batch`] to reuse one).
impl Iterator for EventReader {
    type Item = Result<EventBuffer, IoError>;

    fn next(&mut self) -> Option<Self::Item> {
        let mut b = EventBuffer::new();
        match self.next_batch(&mut b) {
            Ok(true) => Some(Ok(b)),
            Ok(false) => None,
            Err(e) => Some(Err(e)),
        }
    }
}

/// Keep events `from..` of `out` inside `[t0, t1)`, compacting in place.
fn retain_window(out: &mut EventBuffer, from: usize, t0: i64, t1: i64) {
    let labels = !out.labels.is_empty();
    let mut w = from;
    for r in from..out.len() {
        let t = out.t_us[r];
        if t >= t0 && t < t1 {
            out.t_us[w] = t;
            out.x[w] = out.x[r];
            out.y[w] = out.y[r];
            out.on[w] = out.on[r];
            if labels {
                out.labels[w] = out.labels[r];
            }
            w += 1;
        }
    }
    out.t_us.truncate(w);
    out.x.truncate(w);
    out.y.truncate(w);
    out.on.truncate(w);
    if labels {
        out.labels.truncate(w);
    }
}

fn sniff(source: &mut Box<dyn Source>, name: &Path) -> Result<Format, IoError> {
    let io = |source| IoError::Io {
        path: name.to_path_buf(),
        source,
    };
    let mut head = Vec::with_capacity(8192);
    source
        .by_ref()
        .take(8192)
        .read_to_end(&mut head)
        .map_err(io)?;
    source.rewind().map_err(io)?;
    let ext = name.extension().and_then(|e| e.to_str());
    Format::detect_bytes(&head, ext).ok_or_else(|| IoError::UnknownFormat {
        path: name.to_path_buf(),
        reason: format!("{} leading bytes not recognised", head.len()),
    })
}

/// A reusable read buffer over a [`Source`] that knows the file offset of
/// every byte it holds: the binary decoders consume whole words from
/// [`data`](Chunks::data) and [`refill`](Chunks::refill) when short.
pub(crate) struct Chunks {
    src: Box<dyn Source>,
    buf: Vec<u8>,
    pos: usize,
    end: usize,
    /// File offset of `buf[0]`.
    base: u64,
    eof: bool,
}

/// Bytes per read of the binary decoders.
pub(crate) const CHUNK_BYTES: usize = 1 << 18;

impl Chunks {
    /// Start reading at the source's current position, which is `offset`
    /// bytes into the file; `pending` are bytes already read past it.
    pub(crate) fn new(src: Box<dyn Source>, offset: u64, pending: &[u8]) -> Chunks {
        let mut buf = vec![0u8; CHUNK_BYTES.max(pending.len())];
        buf[..pending.len()].copy_from_slice(pending);
        Chunks {
            src,
            buf,
            pos: 0,
            end: pending.len(),
            base: offset,
            eof: false,
        }
    }

    /// The unread bytes held.
    #[inline]
    pub(crate) fn data(&self) -> &[u8] {
        &self.buf[self.pos..self.end]
    }

    /// File offset of `data()[0]`.
    #[inline]
    pub(crate) fn offset(&self) -> u64 {
        self.base + self.pos as u64
    }

    /// Mark `n` bytes of `data()` as used.
    #[inline]
    pub(crate) fn consume(&mut self, n: usize) {
        self.pos = (self.pos + n).min(self.end);
    }

    /// Move the unread tail to the front and read more. Returns `false`
    /// when the source is exhausted and nothing new arrived.
    pub(crate) fn refill(&mut self) -> FResult<bool> {
        if self.eof {
            return Ok(false);
        }
        let tail = self.end - self.pos;
        self.buf.copy_within(self.pos..self.end, 0);
        self.base += self.pos as u64;
        self.pos = 0;
        self.end = tail;
        let mut got_any = false;
        while self.end < self.buf.len() {
            let n = match self.src.read(&mut self.buf[self.end..]) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(Fault::Io(e)),
            };
            if n == 0 {
                self.eof = true;
                break;
            }
            self.end += n;
            got_any = true;
        }
        Ok(got_any)
    }
}

/// Read the `%`-prefixed header lines of a Prophesee file (EVT raw, DAT):
/// each line starting with `%` is one `key value` field; the header ends
/// with `% end` or at the first line that does not start with `%`.
/// Returns the fields and the byte offset where the data begin.
pub(crate) fn read_percent_header(chunks: &mut Chunks) -> FResult<(Vec<(String, String)>, u64)> {
    let mut fields = Vec::new();
    loop {
        if chunks.data().len() < 2 && chunks.refill()? {
            continue;
        }
        let data = chunks.data();
        if data.first() != Some(&b'%') {
            break;
        }
        let Some(nl) = data.iter().position(|&b| b == b'\n') else {
            if data.len() >= 65_536 {
                return Err(Fault::byte(
                    chunks.offset(),
                    "header line longer than 64 KiB",
                ));
            }
            if chunks.refill()? {
                continue;
            }
            return Err(Fault::byte(
                chunks.offset(),
                "file ends inside a `%` header line",
            ));
        };
        let line = String::from_utf8_lossy(&data[1..nl]);
        let line = line.trim();
        let is_end = line == "end";
        if !is_end && !line.is_empty() {
            let (k, v) = line.split_once(char::is_whitespace).unwrap_or((line, ""));
            fields.push((k.to_string(), v.trim().to_string()));
        }
        chunks.consume(nl + 1);
        if is_end {
            break;
        }
    }
    Ok((fields, chunks.offset()))
}
