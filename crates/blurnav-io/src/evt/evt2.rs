//! EVT 2.0: little-endian 32-bit words, type in bits 28–31.
//! CD_OFF (0x0) / CD_ON (0x1): t low 6 bits in 22–27, x in 11–21, y in 0–10;
//! EVT_TIME_HIGH (0x8): t >> 6 in 0–27; t = high << 6 | low.
//! EXT_TRIGGER (0xA), OTHERS (0xE), CONTINUED (0xF) and reserved types are
//! skipped. Events before the first TIME_HIGH have no time and are dropped.

use crate::error::FResult;
use crate::output::{Output, Slots};
use crate::reader::Decoder;
use crate::source::Chunks;

pub(crate) struct Evt2Decoder {
    chunks: Chunks,
    time_high: Option<i64>,
}

impl Evt2Decoder {
    pub(crate) fn new(chunks: Chunks) -> Self {
        Evt2Decoder {
            chunks,
            time_high: None,
        }
    }
}

impl Decoder for Evt2Decoder {
    crate::reader::decode_both_outputs!();
}

impl Evt2Decoder {
    /// The decode loop, for either output. Never more than `max` events
    /// (`max` ≥ 1): one word is at most one event.
    fn decode_to<O: Output>(&mut self, out: &mut O, max: usize) -> FResult<bool> {
        let target = out.len() + max;
        loop {
            let room = target.saturating_sub(out.len());
            let Some(data) = self.chunks.records(4, room, "EVT 2.0 word")? else {
                return Ok(false);
            };
            let n = data.len() / 4;
            let len = out.len();
            // Branch-free on the event/time mix: every non-time word is
            // stored at slot `k`, which advances only for a CD event with a
            // known time (k never passes the word index, so it stays < n).
            let mut slots = out.grow(n);
            let (words, _) = data[..n * 4].as_chunks::<4>();
            let (mut high, mut have_high) = match self.time_high {
                Some(h) => (h, true),
                None => (0, false),
            };
            let mut k = 0usize;
            for w in words {
                let w = u32::from_le_bytes(*w);
                let kind = w >> 28;
                if kind == 0x8 {
                    high = i64::from(w & 0x0fff_ffff) << 6;
                    have_high = true;
                    continue;
                }
                // Field by field, each computed just before its store: a
                // whole event at once keeps more values live than there
                // are registers.
                slots.set_t_us(k, high | i64::from((w >> 22) & 0x3f));
                slots.set_x(k, ((w >> 11) & 0x7ff) as u16);
                slots.set_y(k, (w & 0x7ff) as u16);
                slots.set_on(k, kind == 1);
                k += usize::from(kind <= 1 && have_high);
            }
            // The slots borrow `out` until here.
            drop(slots);
            out.truncate(len + k);
            self.time_high = have_high.then_some(high);
            self.chunks.consume(n * 4);
            if out.len() >= target {
                return Ok(true);
            }
        }
    }
}
