//! Writers for EVT 2.0 and EVT 3.0 with an OpenEB-style header.

use std::io::Write;

use blurnav_core::EventBuffer;

use crate::Metadata;
use crate::error::{FResult, Fault};
use crate::meta::format_date_time;
use crate::writer::{Encoder, Sink};

fn header(meta: &Metadata, evt: &str, fmt_name: &str) -> String {
    let mut h = String::new();
    if let Some(c) = &meta.camera {
        h.push_str(&format!(
            "% camera {}\n",
            c.replace(['\n', '\r'], " ").trim()
        ));
    }
    if let Some(s) = meta.start_time_us {
        h.push_str(&format!("% Date {}\n", format_date_time(s)));
    }
    h.push_str(&format!("% evt {evt}\n"));
    match meta.resolution() {
        Some((w, h2)) => {
            h.push_str(&format!("% format {fmt_name};height={h2};width={w}\n"));
            h.push_str(&format!("% geometry {w}x{h2}\n"));
        }
        None => h.push_str(&format!("% format {fmt_name}\n")),
    }
    h.push_str("% end\n");
    h
}

/// EVT 2.0: a TIME_HIGH word whenever `t >> 6` changes, then one CD word
/// per event. Limits: 0 ≤ t < 2³⁴ µs, x and y < 2048.
pub(crate) struct Evt2Encoder {
    sink: Box<dyn Sink>,
    high: Option<i64>,
    count: u64,
    buf: Vec<u8>,
}

impl Evt2Encoder {
    pub(crate) fn new(mut sink: Box<dyn Sink>, meta: &Metadata) -> FResult<Self> {
        sink.write_all(header(meta, "2.0", "EVT2").as_bytes())?;
        Ok(Evt2Encoder {
            sink,
            high: None,
            count: 0,
            buf: Vec::with_capacity(1 << 16),
        })
    }
}

fn check_xy(index: u64, x: u16, y: u16) -> FResult<()> {
    if x >= 2048 || y >= 2048 {
        return Err(Fault::event(
            index,
            format!("x = {x}, y = {y}: EVT coordinates must be < 2048"),
        ));
    }
    Ok(())
}

impl Encoder for Evt2Encoder {
    fn write(&mut self, ev: &EventBuffer) -> FResult<()> {
        for i in 0..ev.len() {
            let e = ev.get(i);
            let index = self.count + i as u64;
            check_xy(index, e.x, e.y)?;
            if !(0..1i64 << 34).contains(&e.t_us) {
                return Err(Fault::event(
                    index,
                    format!("t = {} µs is outside EVT 2.0's 0..2^34", e.t_us),
                ));
            }
            let high = e.t_us >> 6;
            if self.high != Some(high) {
                self.buf
                    .extend_from_slice(&((0x8u32 << 28) | high as u32).to_le_bytes());
                self.high = Some(high);
            }
            let w = (u32::from(e.on) << 28)
                | (((e.t_us & 0x3f) as u32) << 22)
                | (u32::from(e.x) << 11)
                | u32::from(e.y);
            self.buf.extend_from_slice(&w.to_le_bytes());
            if self.buf.len() >= 1 << 16 {
                self.sink.write_all(&self.buf)?;
                self.buf.clear();
            }
        }
        self.count += ev.len() as u64;
        Ok(())
    }

    fn finish(&mut self) -> FResult<()> {
        self.sink.write_all(&self.buf)?;
        self.buf.clear();
        self.sink.flush()?;
        Ok(())
    }
}

/// EVT 3.0: TIME_HIGH / TIME_LOW when they change (TIME_HIGH in steps of
/// at most 2047 so that a reader sees every 24-bit wrap), EVT_ADDR_Y when
/// the row changes, and runs of same-time, same-row, same-polarity events
/// at increasing x as VECT_BASE_X + VECT_12 masks (single events as
/// EVT_ADDR_X). Needs time-sorted events with t ≥ 0; x and y < 2048.
pub(crate) struct Evt3Encoder {
    sink: Box<dyn Sink>,
    /// Full `t >> 12` last written, if any.
    high: Option<i64>,
    low: Option<u16>,
    y: Option<u16>,
    last_t: i64,
    count: u64,
    buf: Vec<u8>,
}

impl Evt3Encoder {
    pub(crate) fn new(mut sink: Box<dyn Sink>, meta: &Metadata) -> FResult<Self> {
        sink.write_all(header(meta, "3.0", "EVT3").as_bytes())?;
        Ok(Evt3Encoder {
            sink,
            high: None,
            low: None,
            y: None,
            last_t: 0,
            count: 0,
            buf: Vec::with_capacity(1 << 16),
        })
    }

    #[inline]
    fn word(&mut self, kind: u16, payload: u16) {
        self.buf
            .extend_from_slice(&((kind << 12) | (payload & 0x0fff)).to_le_bytes());
    }

    fn set_time(&mut self, t: i64) {
        let high = t >> 12;
        if self.high != Some(high) {
            let mut cur = self.high.unwrap_or(high);
            if self.high.is_none() {
                self.word(0x8, (high & 0xfff) as u16);
            }
            while cur != high {
                cur += (high - cur).min(2047);
                self.word(0x8, (cur & 0xfff) as u16);
            }
            self.high = Some(high);
            self.low = None;
        }
        let low = (t & 0xfff) as u16;
        if self.low != Some(low) {
            self.word(0x6, low);
            self.low = Some(low);
        }
    }
}

impl Encoder for Evt3Encoder {
    fn write(&mut self, ev: &EventBuffer) -> FResult<()> {
        let n = ev.len();
        let mut i = 0;
        while i < n {
            let e = ev.get(i);
            let index = self.count + i as u64;
            check_xy(index, e.x, e.y)?;
            if e.t_us < 0 || e.t_us < self.last_t {
                return Err(Fault::event(
                    index,
                    format!(
                        "t = {} µs after {} µs: EVT 3.0 needs t ≥ 0 and time-sorted events",
                        e.t_us, self.last_t
                    ),
                ));
            }
            self.last_t = e.t_us;
            self.set_time(e.t_us);
            if self.y != Some(e.y) {
                self.word(0x0, e.y);
                self.y = Some(e.y);
            }
            // Gather a run at this (t, y, polarity) with x inside a 12-pixel window.
            let mut mask = 1u16;
            let mut j = i + 1;
            let mut last_x = e.x;
            while j < n && j - i < 64 {
                let f = ev.get(j);
                if f.t_us != e.t_us
                    || f.y != e.y
                    || f.on != e.on
                    || f.x <= last_x
                    || f.x >= e.x + 12
                {
                    break;
                }
                mask |= 1 << (f.x - e.x);
                last_x = f.x;
                j += 1;
            }
            if j - i == 1 {
                self.word(0x2, e.x | (u16::from(e.on) << 11));
            } else {
                self.word(0x3, e.x | (u16::from(e.on) << 11));
                self.word(0x4, mask);
            }
            i = j;
            if self.buf.len() >= 1 << 16 {
                self.sink.write_all(&self.buf)?;
                self.buf.clear();
            }
        }
        self.count += n as u64;
        Ok(())
    }

    fn finish(&mut self) -> FResult<()> {
        self.sink.write_all(&self.buf)?;
        self.buf.clear();
        self.sink.flush()?;
        Ok(())
    }
}
