//! Where a decoder writes its events: an [`EventBuffer`]'s columns or a
//! caller's packed records. The hot decoders' loops are generic over
//! [`Output`], so each format has one decoding body for both, compiled
//! once per output.

use blurnav_core::{EventBuffer, EventLabel};

use crate::PackedEvent;

/// Events being appended, written by index: [`grow`](Output::grow) hands
/// out slots past the end, the decode loop writes candidate events into
/// them (no capacity check per event), then [`truncate`](Output::truncate)
/// keeps those it counted.
pub(crate) trait Output {
    /// The slots [`grow`](Output::grow) hands out.
    type Slots<'s>: Slots
    where
        Self: 's;

    /// Events held.
    fn len(&self) -> usize;

    /// Append `n` slots with unspecified contents and return them, indexed
    /// from 0.
    fn grow(&mut self, n: usize) -> Self::Slots<'_>;

    /// Keep the first `len` events.
    fn truncate(&mut self, len: usize);

    /// The timestamp of event `i`.
    fn t_us(&self, i: usize) -> i64;

    /// Overwrite event `to` with event `from` (compaction by the filters).
    fn copy_event(&mut self, from: usize, to: usize);
}

/// Slots handed out by [`Output::grow`], written field by field: a loop
/// that computes each field just before storing it keeps fewer values
/// live than one that stores a whole event at once.
pub(crate) trait Slots {
    /// Slot `k`'s timestamp.
    fn set_t_us(&mut self, k: usize, t_us: i64);
    /// Slot `k`'s column.
    fn set_x(&mut self, k: usize, x: u16);
    /// Slot `k`'s row.
    fn set_y(&mut self, k: usize, y: u16);
    /// Slot `k`'s polarity.
    fn set_on(&mut self, k: usize, on: bool);

    /// Write a whole event at slot `k`.
    #[inline(always)]
    fn put(&mut self, k: usize, t_us: i64, x: u16, y: u16, on: bool) {
        self.set_t_us(k, t_us);
        self.set_x(k, x);
        self.set_y(k, y);
        self.set_on(k, on);
    }
}

/// An [`EventBuffer`]'s columns past its old end.
pub(crate) struct Columns<'a> {
    t_us: &'a mut [i64],
    x: &'a mut [u16],
    y: &'a mut [u16],
    on: &'a mut [bool],
}

impl Slots for Columns<'_> {
    #[inline(always)]
    fn set_t_us(&mut self, k: usize, t_us: i64) {
        self.t_us[k] = t_us;
    }
    #[inline(always)]
    fn set_x(&mut self, k: usize, x: u16) {
        self.x[k] = x;
    }
    #[inline(always)]
    fn set_y(&mut self, k: usize, y: u16) {
        self.y[k] = y;
    }
    #[inline(always)]
    fn set_on(&mut self, k: usize, on: bool) {
        self.on[k] = on;
    }
}

impl Output for EventBuffer {
    type Slots<'s> = Columns<'s>;

    #[inline]
    fn len(&self) -> usize {
        self.t_us.len()
    }

    #[inline]
    fn grow(&mut self, n: usize) -> Columns<'_> {
        let len = self.t_us.len();
        self.t_us.resize(len + n, 0);
        self.x.resize(len + n, 0);
        self.y.resize(len + n, 0);
        self.on.resize(len + n, false);
        if !self.labels.is_empty() {
            self.labels.resize(len + n, EventLabel::Signal);
        }
        // Four slices of the same length `n`: once `k < n` is checked for
        // one column, the compiler drops the other three checks.
        Columns {
            t_us: &mut self.t_us[len..len + n],
            x: &mut self.x[len..len + n],
            y: &mut self.y[len..len + n],
            on: &mut self.on[len..len + n],
        }
    }

    #[inline]
    fn truncate(&mut self, len: usize) {
        self.t_us.truncate(len);
        self.x.truncate(len);
        self.y.truncate(len);
        self.on.truncate(len);
        self.labels.truncate(len);
    }

    #[inline]
    fn t_us(&self, i: usize) -> i64 {
        self.t_us[i]
    }

    #[inline]
    fn copy_event(&mut self, from: usize, to: usize) {
        self.t_us[to] = self.t_us[from];
        self.x[to] = self.x[from];
        self.y[to] = self.y[from];
        self.on[to] = self.on[from];
        if !self.labels.is_empty() {
            self.labels[to] = self.labels[from];
        }
    }
}

/// A caller's records, filled from the front: `buf[..len]` written.
pub(crate) struct PackedOut<'a> {
    buf: &'a mut [PackedEvent],
    len: usize,
}

impl<'a> PackedOut<'a> {
    /// `buf` with its first `len` records already written.
    pub(crate) fn new(buf: &'a mut [PackedEvent], len: usize) -> Self {
        PackedOut { buf, len }
    }

    /// Records that still fit.
    pub(crate) fn room(&self) -> usize {
        self.buf.len() - self.len
    }

    /// Move as many of `from`'s events as fit to the end, removing them
    /// from `from`.
    pub(crate) fn take_from(&mut self, from: &mut EventBuffer) {
        let n = self.room().min(from.len());
        let at = self.len;
        let dst = &mut self.buf[at..at + n];
        let fields = from.t_us.iter().zip(&from.x).zip(&from.y).zip(&from.on);
        for (d, (((&t, &x), &y), &on)) in dst.iter_mut().zip(fields) {
            *d = PackedEvent::new(t, x, y, on);
        }
        self.len += n;
        from.t_us.drain(..n);
        from.x.drain(..n);
        from.y.drain(..n);
        from.on.drain(..n);
        if !from.labels.is_empty() {
            from.labels.drain(..n);
        }
    }

    /// The slots `len..len + n` as records. Decoders ask only for the room
    /// the reader left them (see `Decoder::packed_slack`).
    #[inline]
    pub(crate) fn tail(&mut self, n: usize) -> &mut [PackedEvent] {
        let at = self.len;
        self.len += n;
        &mut self.buf[at..at + n]
    }
}

impl Slots for &mut [PackedEvent] {
    #[inline(always)]
    fn set_t_us(&mut self, k: usize, t_us: i64) {
        self[k].set_t_us(t_us);
    }
    #[inline(always)]
    fn set_x(&mut self, k: usize, x: u16) {
        self[k].set_x(x);
    }
    #[inline(always)]
    fn set_y(&mut self, k: usize, y: u16) {
        self[k].set_y(y);
    }
    #[inline(always)]
    fn set_on(&mut self, k: usize, on: bool) {
        self[k].set_on(on);
    }
}

impl Output for PackedOut<'_> {
    type Slots<'s>
        = &'s mut [PackedEvent]
    where
        Self: 's;

    #[inline]
    fn len(&self) -> usize {
        self.len
    }

    #[inline]
    fn grow(&mut self, n: usize) -> &mut [PackedEvent] {
        self.tail(n)
    }

    #[inline]
    fn truncate(&mut self, len: usize) {
        self.len = self.len.min(len);
    }

    #[inline]
    fn t_us(&self, i: usize) -> i64 {
        self.buf[i].t_us()
    }

    #[inline]
    fn copy_event(&mut self, from: usize, to: usize) {
        self.buf[to] = self.buf[from];
    }
}
