//! EVT 3.0: little-endian 16-bit words, type in bits 12–15.
//!
//! | type | word | payload |
//! |---|---|---|
//! | 0x0 | EVT_ADDR_Y | y (bits 0–10) |
//! | 0x2 | EVT_ADDR_X | x (0–10), polarity (11): one event |
//! | 0x3 | VECT_BASE_X | base x (0–10), polarity (11) |
//! | 0x4 | VECT_12 | 12-bit mask: events at base x + i; base x += 12 |
//! | 0x5 | VECT_8 | 8-bit mask; base x += 8 |
//! | 0x6 | EVT_TIME_LOW | t bits 0–11 |
//! | 0x8 | EVT_TIME_HIGH | t bits 12–23 |
//!
//! Time is `overflows << 24 | high << 12 | low`. A TIME_HIGH that differs
//! from the last resets the low part to 0; one that drops by 2048 or more
//! counts a wrap of the 24-bit counter. Words before the first TIME_HIGH
//! are skipped; other types (0x7, 0x9 padding, 0xA triggers, 0xE, 0xF) too.

use blurnav_core::EventBuffer;

use crate::error::{FResult, Fault};
use crate::reader::{Chunks, Decoder};

pub(crate) struct Evt3Decoder {
    chunks: Chunks,
    started: bool,
    /// Last TIME_HIGH payload (12 bits).
    high12: u32,
    /// `overflows << 24 | high << 12`.
    time_base: i64,
    time: i64,
    y: u16,
    base_x: u32,
    pol: bool,
}

impl Evt3Decoder {
    pub(crate) fn new(chunks: Chunks) -> Self {
        Evt3Decoder {
            chunks,
            started: false,
            high12: 0,
            time_base: 0,
            time: 0,
            y: 0,
            base_x: 0,
            pol: false,
        }
    }
}

impl Decoder for Evt3Decoder {
    fn decode(&mut self, out: &mut EventBuffer, max: usize) -> FResult<bool> {
        let target = out.len() + max;
        loop {
            let data = self.chunks.data();
            let words = data.len() / 2;
            if words == 0 {
                if self.chunks.refill()? {
                    continue;
                }
                if !self.chunks.data().is_empty() {
                    return Err(Fault::byte(
                        self.chunks.offset(),
                        "file ends one byte into a 2-byte EVT 3.0 word",
                    ));
                }
                return Ok(false);
            }
            let room = target.saturating_sub(out.len()).max(1);
            let n = words.min(room);
            // Columns sized once for the batch's remaining room plus one
            // vector word's worth (a word yields at most 12 events, and the
            // loop stops at the word that fills the batch), written by
            // index and cut back after: no capacity check per word.
            let len = out.len();
            let slots = room + 11;
            out.t_us.resize(len + slots, 0);
            out.x.resize(len + slots, 0);
            out.y.resize(len + slots, 0);
            out.on.resize(len + slots, false);
            let (t_col, x_col, y_col, on_col) = (
                &mut out.t_us[len..],
                &mut out.x[len..],
                &mut out.y[len..],
                &mut out.on[len..],
            );
            let mut k = 0usize;
            let mut s_started = self.started;
            let (mut high12, mut base, mut time) = (self.high12, self.time_base, self.time);
            let (mut y, mut bx, mut pol) = (self.y, self.base_x, self.pol);
            let mut used = n;
            let (pairs, _) = data[..n * 2].as_chunks::<2>();
            for (j, b) in pairs.iter().enumerate() {
                if k >= room {
                    used = j;
                    break;
                }
                let w = u16::from_le_bytes(*b);
                let payload = u32::from(w & 0x0fff);
                let kind = w >> 12;
                if !s_started {
                    if kind != 0x8 {
                        continue;
                    }
                    s_started = true;
                    high12 = payload;
                    base = i64::from(payload) << 12;
                    time = base;
                    continue;
                }
                match kind {
                    0x0 => y = (payload & 0x7ff) as u16,
                    0x2 => {
                        t_col[k] = time;
                        x_col[k] = (payload & 0x7ff) as u16;
                        y_col[k] = y;
                        on_col[k] = payload & 0x800 != 0;
                        k += 1;
                    }
                    0x3 => {
                        bx = payload & 0x7ff;
                        pol = payload & 0x800 != 0;
                    }
                    0x4 | 0x5 => {
                        let (mut m, step) = if kind == 0x4 {
                            (payload, 12)
                        } else {
                            (payload & 0xff, 8)
                        };
                        while m != 0 {
                            let i = m.trailing_zeros();
                            m &= m - 1;
                            // x ≤ 2047 + 11 from an 11-bit base: fits u16.
                            t_col[k] = time;
                            x_col[k] = (bx + i) as u16;
                            y_col[k] = y;
                            on_col[k] = pol;
                            k += 1;
                        }
                        bx = (bx + step) & 0x7ff;
                    }
                    0x6 => time = base | i64::from(payload),
                    0x8 if payload != high12 => {
                        let overflows = (base >> 24) + i64::from(payload + 2048 <= high12);
                        high12 = payload;
                        base = (overflows << 24) | (i64::from(payload) << 12);
                        time = base;
                    }
                    _ => {}
                }
            }
            out.t_us.truncate(len + k);
            out.x.truncate(len + k);
            out.y.truncate(len + k);
            out.on.truncate(len + k);
            self.started = s_started;
            (self.high12, self.time_base, self.time) = (high12, base, time);
            (self.y, self.base_x, self.pol) = (y, bx, pol);
            self.chunks.consume(used * 2);
            if out.len() >= target {
                return Ok(true);
            }
        }
    }
}
