//! EVT 2.0: little-endian 32-bit words, type in bits 28–31.
//! CD_OFF (0x0) / CD_ON (0x1): t low 6 bits in 22–27, x in 11–21, y in 0–10;
//! EVT_TIME_HIGH (0x8): t >> 6 in 0–27; t = high << 6 | low.
//! EXT_TRIGGER (0xA), OTHERS (0xE), CONTINUED (0xF) and reserved types are
//! skipped. Events before the first TIME_HIGH have no time and are dropped.

use blurnav_core::EventBuffer;

use crate::error::{FResult, Fault};
use crate::reader::{Chunks, Decoder, Fill};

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
    fn decode(&mut self, out: &mut EventBuffer, max: usize) -> FResult<bool> {
        let target = out.len() + max;
        loop {
            let data = self.chunks.data();
            let words = data.len() / 4;
            if words == 0 {
                if self.chunks.refill()? {
                    continue;
                }
                if !self.chunks.data().is_empty() {
                    let off = self.chunks.offset();
                    return Err(Fault::byte(
                        off,
                        format!(
                            "file ends {} bytes into a 4-byte EVT 2.0 word",
                            self.chunks.data().len()
                        ),
                    ));
                }
                return Ok(false);
            }
            let room = target.saturating_sub(out.len()).max(1);
            let n = words.min(room);
            let mut fill = Fill::new(out);
            fill.ensure(n);
            let mut high = self.time_high;
            for w in data[..n * 4].chunks_exact(4) {
                let w = u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
                match w >> 28 {
                    t @ (0x0 | 0x1) => {
                        if let Some(h) = high {
                            let t_us = h | i64::from((w >> 22) & 0x3f);
                            fill.put(t_us, ((w >> 11) & 0x7ff) as u16, (w & 0x7ff) as u16, t == 1);
                        }
                    }
                    0x8 => high = Some(i64::from(w & 0x0fff_ffff) << 6),
                    _ => {}
                }
            }
            drop(fill);
            self.time_high = high;
            self.chunks.consume(n * 4);
            if out.len() >= target {
                return Ok(true);
            }
        }
    }
}
