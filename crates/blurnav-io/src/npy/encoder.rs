//! Encoder: Tonic's record layout; the header's shape is patched on finish.

use std::io::{Seek, SeekFrom, Write};

use blurnav_core::EventBuffer;

use crate::error::{FResult, Fault};
use crate::writer::{Encoder, Sink};

pub(crate) struct NpyEncoder {
    sink: Box<dyn Sink>,
    count: u64,
    buf: Vec<u8>,
}

const DESCR: &str = "[('x', '<i2'), ('y', '<i2'), ('t', '<i8'), ('p', '|b1')]";
const RECORD: usize = 13;

/// The version 1.0 header for `count` records, padded so that the data
/// start at a multiple of 64 bytes and so that any count up to `u64::MAX`
/// gives the same length (the count is patched in place on finish).
fn header(count: u64) -> Vec<u8> {
    let dict = format!("{{'descr': {DESCR}, 'fortran_order': False, 'shape': ({count},), }}");
    let widest = format!(
        "{{'descr': {DESCR}, 'fortran_order': False, 'shape': ({},), }}",
        u64::MAX
    );
    let total = (10 + widest.len() + 1).div_ceil(64) * 64;
    let hlen = total - 10;
    let mut h = Vec::with_capacity(total);
    h.extend_from_slice(b"\x93NUMPY\x01\x00");
    h.extend_from_slice(&(hlen as u16).to_le_bytes());
    h.extend_from_slice(dict.as_bytes());
    h.resize(total - 1, b' ');
    h.push(b'\n');
    h
}

impl NpyEncoder {
    pub(crate) fn new(mut sink: Box<dyn Sink>) -> FResult<Self> {
        sink.write_all(&header(0))?;
        Ok(NpyEncoder {
            sink,
            count: 0,
            buf: Vec::with_capacity(RECORD << 12),
        })
    }
}

impl Encoder for NpyEncoder {
    fn write(&mut self, ev: &EventBuffer) -> FResult<()> {
        for i in 0..ev.len() {
            let e = ev.get(i);
            let (Ok(x), Ok(y)) = (i16::try_from(e.x), i16::try_from(e.y)) else {
                return Err(Fault::event(
                    self.count + i as u64,
                    format!(
                        "x = {}, y = {} exceed the i16 range of the npy layout",
                        e.x, e.y
                    ),
                ));
            };
            self.buf.extend_from_slice(&x.to_le_bytes());
            self.buf.extend_from_slice(&y.to_le_bytes());
            self.buf.extend_from_slice(&e.t_us.to_le_bytes());
            self.buf.push(u8::from(e.on));
            if self.buf.len() >= RECORD << 12 {
                self.sink.write_all(&self.buf)?;
                self.buf.clear();
            }
        }
        self.sink.write_all(&self.buf)?;
        self.buf.clear();
        self.count += ev.len() as u64;
        Ok(())
    }

    fn finish(&mut self) -> FResult<()> {
        self.sink.seek(SeekFrom::Start(0))?;
        self.sink.write_all(&header(self.count))?;
        self.sink.seek(SeekFrom::End(0))?;
        self.sink.flush()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_fixed_length() {
        assert_eq!(header(0).len() % 64, 0);
        assert_eq!(header(0).len(), header(u64::MAX).len());
        assert_eq!(header(5).last(), Some(&b'\n'));
    }
}
