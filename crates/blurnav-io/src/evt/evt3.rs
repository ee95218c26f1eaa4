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

use crate::error::FResult;
use crate::output::{Output, Slots};
use crate::reader::Decoder;
use crate::source::Chunks;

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

/// Events past the asked-for count one word can bring: the loop stops at
/// the word that fills the batch, and a VECT_12 word is up to 12 events.
const SLACK: usize = 11;

impl Decoder for Evt3Decoder {
    crate::reader::decode_both_outputs!();

    fn packed_slack(&self) -> usize {
        SLACK
    }
}

impl Evt3Decoder {
    /// The decode loop, for either output: up to `max` events plus
    /// [`SLACK`].
    fn decode_to<O: Output>(&mut self, out: &mut O, max: usize) -> FResult<bool> {
        let target = out.len() + max;
        loop {
            let room = target.saturating_sub(out.len()).max(1);
            let Some(data) = self.chunks.records(2, room, "EVT 3.0 word")? else {
                return Ok(false);
            };
            let n = data.len() / 2;
            // Columns sized once for the batch's remaining room plus one
            // vector word's worth (a word yields at most 12 events, and the
            // loop stops at the word that fills the batch), written by
            // index and cut back after: no capacity check per word.
            let len = out.len();
            let mut slots = out.grow(room + SLACK);
            let mut k = 0usize;
            let mut used = n;
            let (mut pairs, _) = data[..n * 2].as_chunks::<2>();
            if !self.started {
                // Words before the first TIME_HIGH have no time: skip them.
                match pairs.iter().position(|b| b[1] >> 4 == 0x8) {
                    Some(i) => {
                        let payload = u32::from(u16::from_le_bytes(pairs[i]) & 0x0fff);
                        self.started = true;
                        self.high12 = payload;
                        self.time_base = i64::from(payload) << 12;
                        self.time = self.time_base;
                        pairs = &pairs[i + 1..];
                    }
                    None => pairs = &[],
                }
            }
            let (mut high12, mut base, mut time) = (self.high12, self.time_base, self.time);
            let (mut y, mut bx, mut pol) = (self.y, self.base_x, self.pol);
            // Branch-free for the common words (the type sequence is data,
            // so a `match` mispredicts on most words): every other word
            // writes a candidate event at slot `k`, kept only for ADDR_X;
            // y, base x, polarity and time are updated by selects. Only
            // vector words (their run of set bits) and a TIME_HIGH change
            // take branches.
            // The words left are counted from the iterator's own bounds,
            // not a counter of its own: one value fewer live in the loop.
            let mut left = pairs.iter();
            while let Some(b) = left.next() {
                if k >= room {
                    used = n - left.len() - 1;
                    break;
                }
                let w = u16::from_le_bytes(*b);
                let payload = u32::from(w & 0x0fff);
                let kind = w >> 12;
                slots.set_t_us(k, time);
                slots.set_y(k, y);
                let is_v12 = kind == 0x4;
                if is_v12 | (kind == 0x5) {
                    // Each set bit of the mask is an event at base x + i.
                    let mut mask = if is_v12 { payload } else { payload & 0xff };
                    while mask != 0 {
                        let i = mask.trailing_zeros();
                        mask &= mask - 1;
                        // x ≤ 2047 + 11 from an 11-bit base: fits u16.
                        slots.put(k, time, (bx + i) as u16, y, pol);
                        k += 1;
                    }
                    bx = (bx + if is_v12 { 12 } else { 8 }) & 0x7ff;
                } else {
                    slots.set_x(k, (payload & 0x7ff) as u16);
                    slots.set_on(k, payload & 0x800 != 0);
                    k += usize::from(kind == 0x2);
                }
                y = if kind == 0x0 {
                    (payload & 0x7ff) as u16
                } else {
                    y
                };
                let is_base = kind == 0x3;
                bx = if is_base { payload & 0x7ff } else { bx };
                pol = if is_base { payload & 0x800 != 0 } else { pol };
                time = if kind == 0x6 {
                    base | i64::from(payload)
                } else {
                    time
                };
                if kind == 0x8 && payload != high12 {
                    let overflows = (base >> 24) + i64::from(payload + 2048 <= high12);
                    high12 = payload;
                    base = (overflows << 24) | (i64::from(payload) << 12);
                    time = base;
                }
            }
            // The slots borrow `out` until here.
            drop(slots);
            out.truncate(len + k);
            (self.high12, self.time_base, self.time) = (high12, base, time);
            (self.y, self.base_x, self.pol) = (y, bx, pol);
            self.chunks.consume(used * 2);
            if out.len() >= target {
                return Ok(true);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::Format;
    use blurnav_core::{Event, EventBuffer};

    /// The plain state machine, one `match` per word: the reference the
    /// branch-free decoder must agree with exactly.
    fn reference(words: &[u16]) -> Vec<Event> {
        let mut out = Vec::new();
        let (mut started, mut high12, mut base, mut time) = (false, 0u32, 0i64, 0i64);
        let (mut y, mut bx, mut pol) = (0u16, 0u32, false);
        for &w in words {
            let p = u32::from(w & 0xfff);
            let kind = w >> 12;
            if !started {
                if kind == 0x8 {
                    (started, high12, base, time) =
                        (true, p, i64::from(p) << 12, i64::from(p) << 12);
                }
                continue;
            }
            let mut push = |x: u32, on: bool| {
                out.push(Event {
                    t_us: time,
                    x: x as u16,
                    y,
                    on,
                })
            };
            match kind {
                0x0 => y = (p & 0x7ff) as u16,
                0x2 => push(p & 0x7ff, p & 0x800 != 0),
                0x3 => (bx, pol) = (p & 0x7ff, p & 0x800 != 0),
                0x4 | 0x5 => {
                    let bits = if kind == 0x4 { 12 } else { 8 };
                    for i in 0..bits {
                        if p & (1 << i) != 0 {
                            push(bx + i, pol);
                        }
                    }
                    bx = (bx + bits) & 0x7ff;
                }
                0x6 => time = base | i64::from(p),
                0x8 if p != high12 => {
                    let overflows = (base >> 24) + i64::from(p + 2048 <= high12);
                    high12 = p;
                    base = (overflows << 24) | (i64::from(p) << 12);
                    time = base;
                }
                _ => {}
            }
        }
        out
    }

    /// A word stream with every type, dense and sparse vector masks, time
    /// highs that climb and wrap, and junk before the first TIME_HIGH.
    fn words(n: usize, seed: u64) -> Vec<u16> {
        let mut s = seed;
        let mut next = move || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        let mut high = 0u16;
        let mut v = vec![0x2123, 0x4fff, 0x0042];
        while v.len() < n {
            let r = next();
            let p = (r >> 8) as u16 & 0xfff;
            let w = match r % 100 {
                0..=19 => p,           // ADDR_Y
                20..=59 => 0x2000 | p, // ADDR_X
                60..=64 => 0x3000 | p, // VECT_BASE_X
                65..=71 => 0x4000 | p, // VECT_12
                72..=77 => 0x5000 | p, // VECT_8
                78..=89 => 0x6000 | p, // TIME_LOW
                90..=93 => {
                    // TIME_HIGH: mostly +1, sometimes a wrap or a repeat.
                    high = match r % 7 {
                        0 => high,
                        1 => 0xfff,
                        _ => (high + 1) & 0xfff,
                    };
                    0x8000 | high
                }
                _ => ((7 + (r % 9)) as u16) << 12 | p, // other types
            };
            v.push(w);
        }
        v
    }

    fn decode(words: &[u16], batch: usize) -> Vec<Event> {
        let mut bytes = b"% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n".to_vec();
        for w in words {
            bytes.extend_from_slice(&w.to_le_bytes());
        }
        let mut r = crate::OpenOptions::new()
            .format(Format::Evt3)
            .batch_events(batch)
            .open_bytes(bytes, std::path::Path::new("t"))
            .expect("open");
        let (mut all, mut b) = (Vec::new(), EventBuffer::new());
        while r.next_batch(&mut b).expect("decode") {
            assert!(b.len() <= batch + 11, "batch of {} for {batch}", b.len());
            all.extend(b.iter());
        }
        all
    }

    #[test]
    fn branch_free_decoder_matches_the_plain_state_machine() {
        // 300 k words = 600 kB: crosses the 256 KiB read chunks.
        for (seed, n, batches) in [(1, 300_000, &[65_536][..]), (2, 20_000, &[1, 7, 997][..])] {
            let w = words(n, seed);
            let want = reference(&w);
            assert!(want.len() > n / 3, "{} events", want.len());
            for &batch in batches {
                assert_eq!(decode(&w, batch), want, "seed {seed}, batch {batch}");
            }
        }
    }
}
