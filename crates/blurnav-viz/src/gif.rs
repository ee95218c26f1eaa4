//! Animated GIFs, written frame by frame (memory stays one frame).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use crate::VizError;
use crate::quantize::Quantizer;
use crate::rgb::RgbImage;

/// Streams RGB frames into an animated, endlessly looping GIF.
///
/// Each frame gets its own palette of up to 256 colours: frames with at
/// most 256 colours (event frames, masks) are stored exactly; others are
/// quantised by median cut on a 5-5-5 bit histogram, which keeps small
/// markers in rare colours (see `quantize.rs` for why not NeuQuant).
pub struct GifWriter<W: Write> {
    encoder: gif::Encoder<W>,
    width: usize,
    height: usize,
    delay_cs: u16,
    frames: usize,
    quantizer: Box<Quantizer>,
    palette: Vec<u8>,
    indices: Vec<u8>,
}

impl std::fmt::Debug for GifWriter<BufWriter<File>> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GifWriter")
            .field("width", &self.width)
            .field("height", &self.height)
            .field("delay_cs", &self.delay_cs)
            .field("frames", &self.frames)
            .finish()
    }
}

fn gif_dims(width: usize, height: usize) -> Result<(u16, u16), VizError> {
    match (u16::try_from(width), u16::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(VizError::invalid(
            "GIF size",
            format!("{width}×{height} px (each side must be 1..=65535)"),
        )),
    }
}

/// Frame delay in GIF centiseconds; browsers treat < 2 cs as 10 cs, so the
/// shortest honoured delay (20 ms) is the floor.
fn delay_cs(delay_ms: u32) -> u16 {
    ((delay_ms + 5) / 10).clamp(2, u32::from(u16::MAX)) as u16
}

impl GifWriter<BufWriter<File>> {
    /// Create `path` for a `width × height` GIF showing each frame `delay_ms`.
    pub fn create(
        path: impl AsRef<Path>,
        width: usize,
        height: usize,
        delay_ms: u32,
    ) -> Result<Self, VizError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| VizError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(BufWriter::new(file), width, height, delay_ms)
    }
}

impl<W: Write> GifWriter<W> {
    /// A GIF writer on any byte sink.
    pub fn new(writer: W, width: usize, height: usize, delay_ms: u32) -> Result<Self, VizError> {
        let (w, h) = gif_dims(width, height)?;
        let gif_err = |source| VizError::Gif { frame: 0, source };
        let mut encoder = gif::Encoder::new(writer, w, h, &[]).map_err(gif_err)?;
        encoder.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
        Ok(Self {
            encoder,
            width,
            height,
            delay_cs: delay_cs(delay_ms),
            frames: 0,
            quantizer: Box::new(Quantizer::new()),
            palette: Vec::with_capacity(768),
            indices: Vec::new(),
        })
    }

    /// Frames written so far.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Append a frame; it must have the size given at creation.
    pub fn add_frame(&mut self, image: &RgbImage) -> Result<(), VizError> {
        if image.width != self.width
            || image.height != self.height
            || image.data.len() != 3 * image.width * image.height
        {
            return Err(VizError::invalid(
                format!("GIF frame {}", self.frames),
                format!(
                    "{}×{} with {} bytes, the GIF is {}×{}",
                    image.width,
                    image.height,
                    image.data.len(),
                    self.width,
                    self.height
                ),
            ));
        }
        let (w, h) = gif_dims(image.width, image.height)?;
        self.quantizer
            .quantize(&image.data, &mut self.palette, &mut self.indices);
        let mut frame = gif::Frame::from_palette_pixels(
            w,
            h,
            std::mem::take(&mut self.indices),
            self.palette.as_slice(),
            None,
        );
        frame.delay = self.delay_cs;
        self.encoder
            .write_frame(&frame)
            .map_err(|source| VizError::Gif {
                frame: self.frames,
                source,
            })?;
        // Hand the index buffer back for the next frame.
        if let std::borrow::Cow::Owned(v) = std::mem::take(&mut frame.buffer) {
            self.indices = v;
        }
        self.frames += 1;
        Ok(())
    }

    /// Write the trailer and return the sink (flushing is the sink's job).
    pub fn finish(self) -> Result<W, VizError> {
        let n = self.frames;
        self.encoder
            .into_inner()
            .map_err(|source| VizError::Gif { frame: n, source })
    }
}

/// Write `frames` (all the same size) as a looping GIF at `path`, each
/// shown `delay_ms`. At least one frame is required.
pub fn write_gif(
    path: impl AsRef<Path>,
    frames: &[RgbImage],
    delay_ms: u32,
) -> Result<(), VizError> {
    let path = path.as_ref();
    let first = frames
        .first()
        .ok_or_else(|| VizError::invalid("GIF frames", "no frames to write"))?;
    let mut w = GifWriter::create(path, first.width, first.height, delay_ms)?;
    for f in frames {
        w.add_frame(f)?;
    }
    let mut sink = w.finish()?;
    sink.flush().map_err(|source| VizError::Io {
        path: path.to_path_buf(),
        source,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(bytes: &[u8]) -> Vec<(u16, u16, u16, Vec<u8>)> {
        let mut opts = gif::DecodeOptions::new();
        opts.set_color_output(gif::ColorOutput::RGBA);
        let mut dec = match opts.read_info(std::io::Cursor::new(bytes)) {
            Ok(d) => d,
            Err(e) => panic!("{e}"),
        };
        let mut out = Vec::new();
        while let Ok(Some(f)) = dec.read_next_frame() {
            out.push((f.width, f.height, f.delay, f.buffer.to_vec()));
        }
        out
    }

    #[test]
    fn frames_round_trip() {
        let mut a = RgbImage::new(32, 16, [0, 0, 0]);
        a.fill_rect(4, 4, 8, 8, [255, 128, 0]);
        let b = RgbImage::new(32, 16, [10, 200, 30]);
        let mut w = GifWriter::new(Vec::new(), 32, 16, 100).unwrap_or_else(|e| panic!("{e}"));
        w.add_frame(&a).unwrap_or_else(|e| panic!("{e}"));
        w.add_frame(&b).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(w.frames(), 2);
        let bytes = w.finish().unwrap_or_else(|e| panic!("{e}"));
        let frames = decode(&bytes);
        assert_eq!(frames.len(), 2);
        assert_eq!((frames[0].0, frames[0].1, frames[0].2), (32, 16, 10));
        // Few colours: stored exactly.
        let px = |f: &Vec<u8>, x: usize, y: usize| {
            [
                f[4 * (y * 32 + x)],
                f[4 * (y * 32 + x) + 1],
                f[4 * (y * 32 + x) + 2],
            ]
        };
        assert_eq!(px(&frames[0].3, 5, 5), [255, 128, 0]);
        assert_eq!(px(&frames[0].3, 0, 0), [0, 0, 0]);
        assert_eq!(px(&frames[1].3, 31, 15), [10, 200, 30]);
    }

    #[test]
    fn many_colours_are_quantised_closely() {
        // A smooth gradient over all three channels, 4096 colours.
        let (w, h) = (64, 64);
        let mut img = RgbImage::new(w, h, [0; 3]);
        for y in 0..h {
            for x in 0..w {
                img.put(
                    x,
                    y,
                    [(x * 4) as u8, (y * 4) as u8, (255 - 2 * (x + y)) as u8],
                );
            }
        }
        let mut gw = GifWriter::new(Vec::new(), w, h, 40).unwrap_or_else(|e| panic!("{e}"));
        gw.add_frame(&img).unwrap_or_else(|e| panic!("{e}"));
        let frames = decode(&gw.finish().unwrap_or_default());
        let f = &frames[0].3;
        let mut err = 0f64;
        let mut err_332 = 0f64;
        // Baseline: the fixed 3-3-2 palette (8×8×4 levels) a naive writer would use.
        let q = |v: u8, levels: u32| -> f64 {
            let step = 255.0 / f64::from(levels - 1);
            (f64::from(v) / step).round() * step
        };
        for (i, p) in img.data.chunks(3).enumerate() {
            for k in 0..3 {
                err += (f64::from(p[k]) - f64::from(f[4 * i + k])).abs();
                err_332 += (f64::from(p[k]) - q(p[k], if k == 2 { 4 } else { 8 })).abs();
            }
        }
        let n = (3 * w * h) as f64;
        let (mean, mean_332) = (err / n, err_332 / n);
        // Median cut measures 3.5 here; NeuQuant (speed 10) measured 8.2 and
        // the fixed 3-3-2 palette gives 13.4.
        assert!(
            mean < 4.5 && mean < 0.35 * mean_332,
            "mean abs error {mean} (3-3-2 palette: {mean_332})"
        );
    }

    #[test]
    fn wrong_frame_size_is_an_error() {
        let mut w = GifWriter::new(Vec::new(), 8, 8, 50).unwrap_or_else(|e| panic!("{e}"));
        let e = w
            .add_frame(&RgbImage::new(4, 8, [0; 3]))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains("GIF frame 0") && e.contains("4×8"), "{e}");
        assert!(GifWriter::new(Vec::new(), 0, 8, 50).is_err());
        assert!(GifWriter::new(Vec::new(), 70_000, 8, 50).is_err());
    }
}
