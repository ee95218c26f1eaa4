//! Events as packed 13-byte records, the layout faery gives numpy: what
//! [`EventReader::next_packed`](crate::EventReader::next_packed) writes into
//! a buffer the caller owns.

use blurnav_core::Event;
use zerocopy::little_endian::{I64, U16};
use zerocopy::{FromBytes, Immutable, IntoBytes, KnownLayout, Unaligned};

/// One event as a packed 13-byte record: `t` (µs, little-endian 64-bit) at
/// byte 0, `x` (`u16` LE) at 8, `y` (`u16` LE) at 10 and the polarity at 12
/// (1 = ON, 0 = OFF). That is faery's numpy dtype
/// `[('t','<u8'), ('x','<u2'), ('y','<u2'), (('p','on'),'?')]`, so a
/// slice of these is an event array's memory, byte for byte.
///
/// `t` holds the bits of the `i64` timestamp: [`t_us`](Self::t_us) gives
/// it back signed, while a reader of the layout as `u64` (numpy) sees a
/// negative time as a value of 2^63 or more.
///
/// ```
/// use blurnav_core::Event;
/// use blurnav_io::PackedEvent;
///
/// let e = Event { t_us: 1_000, x: 3, y: 4, on: true };
/// let p = PackedEvent::from(e);
/// assert_eq!(p.to_bytes()[..8], 1_000u64.to_le_bytes());
/// assert_eq!(Event::from(p), e);
/// ```
#[derive(
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    Default,
    FromBytes,
    IntoBytes,
    KnownLayout,
    Immutable,
    Unaligned,
)]
#[repr(C)]
pub struct PackedEvent {
    // Byte-order types of alignment 1: a record is written with one store
    // per field, not one per byte.
    t_us: I64,
    x: U16,
    y: U16,
    on: u8,
}

impl PackedEvent {
    /// Bytes per record.
    pub const BYTES: usize = 13;

    /// The record of one event's fields.
    #[inline(always)]
    pub fn new(t_us: i64, x: u16, y: u16, on: bool) -> Self {
        PackedEvent {
            t_us: I64::new(t_us),
            x: U16::new(x),
            y: U16::new(y),
            on: u8::from(on),
        }
    }

    /// The record whose bytes are `bytes` (a polarity byte other than 0
    /// reads as ON).
    pub fn from_bytes(bytes: [u8; PackedEvent::BYTES]) -> Self {
        zerocopy::transmute!(bytes)
    }

    /// Timestamp, µs.
    #[inline]
    pub fn t_us(&self) -> i64 {
        self.t_us.get()
    }

    /// Column.
    #[inline]
    pub fn x(&self) -> u16 {
        self.x.get()
    }

    /// Row.
    #[inline]
    pub fn y(&self) -> u16 {
        self.y.get()
    }

    /// Polarity (true = ON).
    #[inline]
    pub fn on(&self) -> bool {
        self.on != 0
    }

    #[inline(always)]
    pub(crate) fn set_t_us(&mut self, t_us: i64) {
        self.t_us = I64::new(t_us);
    }

    #[inline(always)]
    pub(crate) fn set_x(&mut self, x: u16) {
        self.x = U16::new(x);
    }

    #[inline(always)]
    pub(crate) fn set_y(&mut self, y: u16) {
        self.y = U16::new(y);
    }

    #[inline(always)]
    pub(crate) fn set_on(&mut self, on: bool) {
        self.on = u8::from(on);
    }

    /// The record's bytes.
    pub fn to_bytes(&self) -> [u8; PackedEvent::BYTES] {
        zerocopy::transmute!(*self)
    }

    /// `bytes` viewed as records, without a copy: how a byte buffer
    /// allocated elsewhere (numpy's memory for an event array) is handed
    /// to [`EventReader::next_packed`](crate::EventReader::next_packed).
    /// `None` when its length is not a multiple of [`BYTES`](Self::BYTES).
    pub fn slice_from_bytes_mut(bytes: &mut [u8]) -> Option<&mut [PackedEvent]> {
        <[PackedEvent]>::mut_from_bytes(bytes).ok()
    }
}

impl From<Event> for PackedEvent {
    fn from(e: Event) -> Self {
        PackedEvent::new(e.t_us, e.x, e.y, e.on)
    }
}

impl From<PackedEvent> for Event {
    fn from(p: PackedEvent) -> Self {
        Event {
            t_us: p.t_us(),
            x: p.x(),
            y: p.y(),
            on: p.on(),
        }
    }
}

impl std::fmt::Debug for PackedEvent {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PackedEvent")
            .field("t_us", &self.t_us())
            .field("x", &self.x())
            .field("y", &self.y())
            .field("on", &self.on())
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::PackedEvent;

    #[test]
    fn fields_sit_at_faerys_offsets_and_negative_times_survive() {
        let p = PackedEvent::new(-5, 0x0102, 0x0304, true);
        let b = p.to_bytes();
        assert_eq!(b[..8], (-5i64).to_le_bytes());
        assert_eq!(b[8..], [0x02, 0x01, 0x04, 0x03, 1]);
        assert_eq!((p.t_us(), p.x(), p.y(), p.on()), (-5, 0x0102, 0x0304, true));
    }

    #[test]
    fn byte_buffers_view_as_records_only_in_whole_records() {
        let mut bytes = vec![0u8; 26];
        let recs = PackedEvent::slice_from_bytes_mut(&mut bytes).expect("two records");
        recs[1] = PackedEvent::new(7, 1, 2, false);
        assert_eq!(bytes[13..21], 7i64.to_le_bytes());
        assert!(PackedEvent::slice_from_bytes_mut(&mut [0u8; 14]).is_none());
    }
}
