//! EVT 2.1: 64-bit words, type in bits 60–63. EVT_NEG (0x0) / EVT_POS (0x1):
//! t low 6 bits in 54–59, x (a multiple of 32) in 43–53, y in 32–42, and a
//! 32-bit mask in 0–31: one event at `x + i` for each set bit `i`.
//! EVT_TIME_HIGH (0x8): t >> 6 in 32–59. Other types are skipped.

use blurnav_core::EventBuffer;

use crate::error::{FResult, Fault};
use crate::reader::{Chunks, Decoder};

pub(crate) struct Evt21Decoder {
    chunks: Chunks,
    legacy: bool,
    time_high: Option<i64>,
}

impl Evt21Decoder {
    pub(crate) fn new(chunks: Chunks, legacy: bool) -> Self {
        Evt21Decoder {
            chunks,
            legacy,
            time_high: None,
        }
    }
}

impl Decoder for Evt21Decoder {
    fn decode(&mut self, out: &mut EventBuffer, max: usize) -> FResult<bool> {
        let target = out.len() + max;
        loop {
            let data = self.chunks.data();
            let words = data.len() / 8;
            if words == 0 {
                if self.chunks.refill()? {
                    continue;
                }
                if !self.chunks.data().is_empty() {
                    return Err(Fault::byte(
                        self.chunks.offset(),
                        format!(
                            "file ends {} bytes into an 8-byte EVT 2.1 word",
                            self.chunks.data().len()
                        ),
                    ));
                }
                return Ok(false);
            }
            // A word holds up to 32 events.
            let room = target.saturating_sub(out.len()).div_ceil(32).max(1);
            let n = words.min(room);
            let mut high = self.time_high;
            for b in data[..n * 8].chunks_exact(8) {
                let lo = u32::from_le_bytes([b[0], b[1], b[2], b[3]]);
                let hi = u32::from_le_bytes([b[4], b[5], b[6], b[7]]);
                let w = if self.legacy {
                    (u64::from(lo) << 32) | u64::from(hi)
                } else {
                    (u64::from(hi) << 32) | u64::from(lo)
                };
                match w >> 60 {
                    t @ (0x0 | 0x1) => {
                        let Some(h) = high else { continue };
                        let ts = h | ((w >> 54) & 0x3f) as i64;
                        let x0 = ((w >> 43) & 0x7ff) as u32;
                        let y = ((w >> 32) & 0x7ff) as u16;
                        let mut mask = w as u32;
                        while mask != 0 {
                            let i = mask.trailing_zeros();
                            mask &= mask - 1;
                            let x = x0 + i;
                            // x0 ≤ 2047 and i ≤ 31: always within u16.
                            out.t_us.push(ts);
                            out.x.push(x as u16);
                            out.y.push(y);
                            out.on.push(t == 1);
                        }
                    }
                    0x8 => high = Some((((w >> 32) & 0x0fff_ffff) as i64) << 6),
                    _ => {}
                }
            }
            self.time_high = high;
            self.chunks.consume(n * 8);
            if out.len() >= target {
                return Ok(true);
            }
        }
    }
}
