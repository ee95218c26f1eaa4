//! The streaming reader: a format's decoder behind one batch interface.

use std::io::{Read, SeekFrom};
use std::path::{Path, PathBuf};

use blurnav_core::EventBuffer;

use crate::error::FResult;
use crate::format::SNIFF_BYTES;
use crate::output::{Output, PackedOut};
use crate::source::{Source, Stream};
use crate::{Format, IoError, Metadata, PackedEvent};

/// One format's decoder: an explicit state machine over a [`Source`] that
/// appends events to the caller's buffer. It reads its source forward;
/// only [`seek_to_time_us`](Decoder::seek_to_time_us) moves it elsewhere.
pub(crate) trait Decoder: Send {
    /// Append events to `out`, stopping soon after `max` were appended (a
    /// word or packet is never split, so a few more may come). Returns
    /// `Ok(false)` once the stream is exhausted.
    fn decode(&mut self, out: &mut EventBuffer, max: usize) -> FResult<bool>;

    /// As [`decode`](Decoder::decode), into packed records: the same
    /// events, the same stops and faults. `out` has room for `max` plus
    /// [`packed_slack`](Decoder::packed_slack) more events. The default
    /// decodes into `spill` (empty on entry) and moves what fits, leaving
    /// the rest there for the reader to deliver first next time; the hot
    /// formats write the records straight from their one decode loop.
    fn decode_packed(
        &mut self,
        out: &mut PackedOut<'_>,
        max: usize,
        spill: &mut EventBuffer,
    ) -> FResult<bool> {
        pack_through_spill(self, out, max, spill)
    }

    /// How many events past `max` [`decode_packed`](Decoder::decode_packed)
    /// may write (a word or packet is never split): the reader asks for
    /// that much less than the room it has, and goes through the spill
    /// when it has no more room than this.
    fn packed_slack(&self) -> usize {
        0
    }

    /// A hint that only events with `t0_us <= t < t1_us` are wanted; a
    /// decoder that can skip (AEDAT4 data table) does so. Events outside
    /// may still come; the reader filters them.
    fn restrict_time(&mut self, _t0_us: i64, _t1_us: i64) -> FResult<()> {
        Ok(())
    }

    /// Whether the file indexes its events by time (AEDAT4's data table).
    fn has_time_index(&self) -> bool {
        false
    }

    /// True when every event decoded so far is known to lie at or after
    /// 0 µs without a pass over them: the decoder checked as it went
    /// (AEDAT4). Formats with unsigned time need not say so (see
    /// [`Format::time_is_unsigned`]).
    fn times_known_nonnegative(&self) -> bool {
        false
    }

    /// Move to the first packet that may hold events at or after `t_us`,
    /// by the time index. Called only when
    /// [`has_time_index`](Decoder::has_time_index) is true.
    fn seek_to_time_us(&mut self, _t_us: i64) -> FResult<()> {
        Ok(())
    }

    /// A forward-only stream whose decoder has delivered every byte that
    /// has arrived: the reader hands over the batch it has instead of
    /// waiting for more (a live camera's packets). Files never are.
    fn drained(&self) -> bool {
        false
    }

    /// Pass over packets whose payload does not decode, keeping their
    /// faults (AEDAT4); other decoders have no packets to skip.
    fn skip_bad_packets(&mut self, _on: bool) {}

    /// Move the faults of the packets skipped into `into`; returns how
    /// many more were skipped than kept.
    fn take_skipped(&mut self, _into: &mut Vec<crate::error::Fault>) -> u64 {
        0
    }
}

/// The two decode methods of a [`Decoder`] whose one decode loop,
/// `decode_to`, is generic over [`Output`]: both outputs run it.
macro_rules! decode_both_outputs {
    () => {
        fn decode(
            &mut self,
            out: &mut blurnav_core::EventBuffer,
            max: usize,
        ) -> crate::error::FResult<bool> {
            self.decode_to(out, max)
        }

        fn decode_packed(
            &mut self,
            out: &mut crate::output::PackedOut<'_>,
            max: usize,
            _spill: &mut blurnav_core::EventBuffer,
        ) -> crate::error::FResult<bool> {
            self.decode_to(out, max)
        }
    };
}
pub(crate) use decode_both_outputs;

/// Default number of events per batch: 16 Ki events (208 KiB of columns)
/// keep the batch, the read buffer and a decoded packet inside a core's L2
/// cache (the figures: `cargo bench -p blurnav-io --bench decode`, README).
pub const DEFAULT_BATCH_EVENTS: usize = 1 << 14;

/// A streaming reader of one recording: the header's [`Metadata`] and the
/// events in batches, in file order, with memory bounded by the batch size
/// and the format's packet size whatever the file size. Made by
/// [`open`](crate::open) or [`OpenOptions`](crate::OpenOptions).
///
/// ```no_run
/// # fn main() -> Result<(), blurnav_io::IoError> {
/// let mut reader = blurnav_io::open("rec.aedat4")?;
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
    /// After a seek: events before this time are dropped until the first
    /// one at or after it arrives.
    seek_target_us: Option<i64>,
    /// Events decoded but not yet delivered, unfiltered: what did not fit
    /// the caller's records in [`next_packed`](Self::next_packed). Both
    /// `next_*` methods deliver these first.
    spill: EventBuffer,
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
    /// The reader of `source` in `format` (sniffed when `None`), its header
    /// read; `name` is used in error messages and as the extension hint.
    pub(crate) fn new(
        mut source: Box<dyn Source>,
        format: Option<Format>,
        name: &Path,
        batch_events: usize,
    ) -> Result<EventReader, IoError> {
        let format = match format {
            Some(f) => f,
            None => {
                let (f, s) = sniff(source, name)?;
                source = s;
                f
            }
        };
        let (meta, decoder) = crate::decoder_for(format, source).map_err(|f| f.at(name))?;
        Ok(EventReader {
            path: name.to_path_buf(),
            meta,
            decoder,
            batch_events: batch_events.max(1),
            window: None,
            seek_target_us: None,
            spill: EventBuffer::new(),
            done: false,
        })
    }

    /// The header's facts.
    pub fn metadata(&self) -> &Metadata {
        &self.meta
    }

    pub(crate) fn metadata_mut(&mut self) -> &mut Metadata {
        &mut self.meta
    }

    /// The file (or name) being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Events per batch (see [`OpenOptions::batch_events`](crate::OpenOptions::batch_events)).
    pub fn batch_events(&self) -> usize {
        self.batch_events
    }

    /// Deliver only events with `t0_us <= t < t1_us`; where the file
    /// indexes time, packets wholly outside are skipped undecoded.
    pub(crate) fn restrict_time(&mut self, t0_us: i64, t1_us: i64) -> Result<(), IoError> {
        self.window = Some((t0_us, t1_us));
        self.decoder
            .restrict_time(t0_us, t1_us)
            .map_err(|f| f.at(&self.path))
    }

    /// Whether the file indexes its events by time, so that
    /// [`seek_to_time_us`](Self::seek_to_time_us) works: AEDAT4 files with
    /// a readable data table (DV and blurnav write one). Other formats have
    /// no index.
    pub fn has_time_index(&self) -> bool {
        self.decoder.has_time_index()
    }

    /// True when every event delivered so far is known to lie at or after
    /// 0 µs, so a caller that stores time unsigned (faery's layout, as
    /// [`next_packed`](Self::next_packed) fills it) can skip checking: the
    /// format's time is unsigned ([`Format::time_is_unsigned`]), or the
    /// decoder checked each packet as it read it (AEDAT4). False means
    /// "not known", not "there is one".
    pub fn times_known_nonnegative(&self) -> bool {
        self.meta.format.time_is_unsigned() || self.decoder.times_known_nonnegative()
    }

    /// Continue reading at the first event with `t >= t_us` (forward or
    /// back), found through the file's time index: the packet that may
    /// hold it is decoded, and its earlier events dropped. In a file whose
    /// time goes back, events after that first one come as stored. A time
    /// window set at opening still applies.
    ///
    /// # Errors
    ///
    /// [`IoError::Unsupported`] naming the format when the file has no
    /// time index (see [`has_time_index`](Self::has_time_index)); to read
    /// from a time onwards in such a file, open it with
    /// [`OpenOptions::time_window_us`](crate::OpenOptions::time_window_us),
    /// which scans. [`IoError::Io`] when the seek itself fails.
    pub fn seek_to_time_us(&mut self, t_us: i64) -> Result<(), IoError> {
        if !self.decoder.has_time_index() {
            return Err(IoError::Unsupported {
                path: self.path.clone(),
                format: self.meta.format,
                reason: "this file has no time index to seek by (AEDAT4 files with a data \
                         table have one); a time window (`OpenOptions::time_window_us`) \
                         scans instead"
                    .into(),
            });
        }
        self.decoder
            .seek_to_time_us(t_us)
            .map_err(|f| f.at(&self.path))?;
        self.seek_target_us = Some(t_us);
        self.spill.clear();
        self.done = false;
        Ok(())
    }

    /// Replace `out`'s contents with the next batch (keeping its
    /// allocations). Returns `Ok(false)`, with `out` empty, at the end.
    /// After an error the reader is finished.
    ///
    /// # Errors
    ///
    /// [`IoError::Malformed`], [`IoError::Line`] or [`IoError::Object`]
    /// naming where the file breaks its format, and [`IoError::Io`] when a
    /// read fails.
    pub fn next_batch(&mut self, out: &mut EventBuffer) -> Result<bool, IoError> {
        out.clear();
        if !self.spill.is_empty() {
            out.extend_from(&self.spill);
            self.spill.clear();
            self.filter(out, 0);
        }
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
            self.filter(out, before);
            if !out.is_empty() && self.decoder.drained() {
                break;
            }
        }
        Ok(!out.is_empty())
    }

    /// Fill `out` from the front with the next events as packed records
    /// (faery's 13-byte layout, [`PackedEvent`]) and return how many were
    /// written: the events [`next_batch`](Self::next_batch) would give, in
    /// the same order, through the same time window and seek, written
    /// once, straight into the caller's memory. Fewer than `out.len()`
    /// only at the end of the recording (0 from then on) or when a live
    /// stream has delivered all that has arrived, as `next_batch` hands
    /// over a short batch. The batch size plays no part: `out` sets it.
    /// After an error the reader is finished.
    ///
    /// ```no_run
    /// # fn main() -> Result<(), blurnav_io::IoError> {
    /// use blurnav_io::PackedEvent;
    /// let mut reader = blurnav_io::open("rec.raw")?;
    /// let mut records = vec![PackedEvent::default(); 1 << 14];
    /// loop {
    ///     let n = reader.next_packed(&mut records)?;
    ///     if n == 0 {
    ///         break;
    ///     }
    ///     println!("{n} events from t = {} µs", records[0].t_us());
    /// }
    /// # Ok(()) }
    /// ```
    ///
    /// # Errors
    ///
    /// As [`next_batch`](Self::next_batch).
    pub fn next_packed(&mut self, out: &mut [PackedEvent]) -> Result<usize, IoError> {
        let mut out = PackedOut::new(out, 0);
        while out.room() > 0 {
            let before = out.len();
            if !self.spill.is_empty() {
                out.take_from(&mut self.spill);
            } else if self.done {
                break;
            } else {
                let room = out.room();
                let slack = self.decoder.packed_slack();
                let r = if room > slack {
                    self.decoder
                        .decode_packed(&mut out, room - slack, &mut self.spill)
                } else {
                    pack_through_spill(&mut *self.decoder, &mut out, room, &mut self.spill)
                };
                match r {
                    Ok(more) => self.done = !more,
                    Err(fault) => {
                        self.done = true;
                        self.spill.clear();
                        return Err(fault.at(&self.path));
                    }
                }
            }
            self.filter(&mut out, before);
            if out.len() > 0 && self.spill.is_empty() && self.decoder.drained() {
                break;
            }
        }
        Ok(out.len())
    }

    /// Apply the seek target and the time window to events `from..` of
    /// `out`, the events just delivered.
    fn filter<O: Output>(&mut self, out: &mut O, from: usize) {
        if let Some(t) = self.seek_target_us
            && drop_until(out, from, t)
        {
            self.seek_target_us = None;
        }
        if let Some((t0, t1)) = self.window {
            retain_window(out, from, t0, t1);
        }
    }

    /// Pass over packets whose payload does not decode instead of ending
    /// the reader (see [`OpenOptions::skip_bad_packets`](crate::OpenOptions::skip_bad_packets)).
    pub(crate) fn skip_bad_packets(&mut self, on: bool) {
        self.decoder.skip_bad_packets(on);
    }

    /// The faults of the packets skipped since the last call (with
    /// [`OpenOptions::skip_bad_packets`](crate::OpenOptions::skip_bad_packets)),
    /// each naming its byte offset, and how many more were skipped than
    /// kept (a flood of bad packets keeps a bounded number).
    pub fn take_skipped(&mut self) -> (Vec<IoError>, u64) {
        let mut faults = Vec::new();
        let more = self.decoder.take_skipped(&mut faults);
        (faults.into_iter().map(|f| f.at(&self.path)).collect(), more)
    }

    /// Read everything left into one buffer.
    ///
    /// # Errors
    ///
    /// As [`next_batch`](Self::next_batch).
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

/// [`Decoder::decode_packed`] through columns: decode into `spill`
/// (empty on entry), then move what fits into `out`; the rest stays in
/// `spill`, to be delivered first next time.
pub(crate) fn pack_through_spill<D: Decoder + ?Sized>(
    decoder: &mut D,
    out: &mut PackedOut<'_>,
    max: usize,
    spill: &mut EventBuffer,
) -> FResult<bool> {
    let more = decoder.decode(spill, max)?;
    out.take_from(spill);
    Ok(more)
}

/// Remove events `from..` of `out` before the first one with `t >= t_us`;
/// true once that one was found.
fn drop_until<O: Output>(out: &mut O, from: usize, t_us: i64) -> bool {
    let len = out.len();
    let first = (from..len).find(|&i| out.t_us(i) >= t_us);
    let cut = first.unwrap_or(len);
    for (to, r) in (from..).zip(cut..len) {
        out.copy_event(r, to);
    }
    out.truncate(len - (cut - from));
    first.is_some()
}

/// Keep events `from..` of `out` inside `[t0, t1)`, compacting in place.
fn retain_window<O: Output>(out: &mut O, from: usize, t0: i64, t1: i64) {
    let mut w = from;
    for r in from..out.len() {
        let t = out.t_us(r);
        if t >= t0 && t < t1 {
            if w != r {
                out.copy_event(r, w);
            }
            w += 1;
        }
    }
    out.truncate(w);
}

/// Tell the format from the first bytes (and `name`'s extension) and
/// return a source that starts at byte 0 again: rewound where it can be,
/// else the bytes read chained before the rest of the stream.
fn sniff(mut source: Box<dyn Source>, name: &Path) -> Result<(Format, Box<dyn Source>), IoError> {
    let io = |source| IoError::Io {
        path: name.to_path_buf(),
        source,
    };
    let mut head = Vec::with_capacity(SNIFF_BYTES);
    source
        .by_ref()
        .take(SNIFF_BYTES as u64)
        .read_to_end(&mut head)
        .map_err(io)?;
    let ext = name.extension().and_then(|e| e.to_str());
    let format = Format::detect_bytes(&head, ext).ok_or_else(|| IoError::UnknownFormat {
        path: name.to_path_buf(),
        reason: format!("{} leading bytes not recognised", head.len()),
    })?;
    let source: Box<dyn Source> = match source.random_access() {
        Some(s) => {
            s.seek(SeekFrom::Start(0)).map_err(io)?;
            source
        }
        None => Box::new(Stream(std::io::Cursor::new(head).chain(source))),
    };
    Ok((format, source))
}
