//! Writer for `t x y p` text (seconds) and CSV (`t_us,x,y,p`).

use std::io::Write;

use blurnav_core::EventBuffer;

use super::format_seconds;
use crate::error::FResult;
use crate::writer::{Encoder, Sink};
use crate::{Format, Metadata};

pub(crate) struct TextEncoder {
    sink: Box<dyn Sink>,
    csv: bool,
    line: String,
}

impl TextEncoder {
    pub(crate) fn new(format: Format, mut sink: Box<dyn Sink>, meta: &Metadata) -> FResult<Self> {
        let csv = format == Format::Csv;
        let mut head = String::new();
        head.push_str(if csv {
            "# blurnav events, t in microseconds\n"
        } else {
            "# blurnav events: t[s] x y p\n"
        });
        if let Some(w) = meta.width {
            head.push_str(&format!("# width {w}\n"));
        }
        if let Some(h) = meta.height {
            head.push_str(&format!("# height {h}\n"));
        }
        if let Some(c) = &meta.camera {
            // One line: a newline in a name would end the comment.
            head.push_str(&format!(
                "# camera {}\n",
                c.replace(['\n', '\r'], " ").trim()
            ));
        }
        if let Some(s) = meta.start_time_us {
            head.push_str(&format!("# start_time_us {s}\n"));
        }
        if csv {
            head.push_str("t_us,x,y,p\n");
        }
        sink.write_all(head.as_bytes())?;
        Ok(TextEncoder {
            sink,
            csv,
            line: String::with_capacity(1 << 16),
        })
    }
}

impl Encoder for TextEncoder {
    fn write(&mut self, ev: &EventBuffer) -> FResult<()> {
        use std::fmt::Write as _;
        for i in 0..ev.len() {
            let e = ev.get(i);
            if self.csv {
                let _ = write!(self.line, "{},", e.t_us);
            } else {
                format_seconds(e.t_us, &mut self.line);
                self.line.push(' ');
            }
            let sep = if self.csv { ',' } else { ' ' };
            let _ = writeln!(self.line, "{}{sep}{}{sep}{}", e.x, e.y, u8::from(e.on));
            if self.line.len() > (1 << 16) - 64 {
                self.sink.write_all(self.line.as_bytes())?;
                self.line.clear();
            }
        }
        self.sink.write_all(self.line.as_bytes())?;
        self.line.clear();
        Ok(())
    }

    fn finish(&mut self) -> FResult<()> {
        self.sink.flush()?;
        Ok(())
    }
}
