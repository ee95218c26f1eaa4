//! [`RgbImage`], the picture every function here produces, and PNG I/O.

use std::io::Write;
use std::path::Path;

use crate::VizError;

/// An 8-bit sRGB colour `[r, g, b]`.
pub type Rgb = [u8; 3];

/// An RGB8 image, row-major: pixel `(x, y)` is `data[3 * (y * width + x)..][..3]`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RgbImage {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `3 * width * height` bytes, R G B per pixel, sRGB-encoded.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// An image filled with `colour`.
    pub fn new(width: usize, height: usize, colour: Rgb) -> Self {
        let mut data = Vec::with_capacity(3 * width * height);
        for _ in 0..width * height {
            data.extend_from_slice(&colour);
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// Wrap existing bytes; `None` unless `data.len() == 3 * width * height`.
    pub fn from_vec(width: usize, height: usize, data: Vec<u8>) -> Option<Self> {
        (data.len() == 3 * width * height).then_some(Self {
            width,
            height,
            data,
        })
    }

    /// Resize to `width × height` filled with `colour`, reusing the allocation.
    pub fn reset(&mut self, width: usize, height: usize, colour: Rgb) {
        self.width = width;
        self.height = height;
        self.data.clear();
        self.data.reserve(3 * width * height);
        for _ in 0..width * height {
            self.data.extend_from_slice(&colour);
        }
    }

    /// The colour at `(x, y)`, `None` outside the image.
    pub fn get(&self, x: usize, y: usize) -> Option<Rgb> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let i = 3 * (y * self.width + x);
        let p = self.data.get(i..i + 3)?;
        Some([p[0], p[1], p[2]])
    }

    /// Set `(x, y)` to `colour`; silently ignores points outside the image,
    /// so that shapes may be clipped by the border.
    pub fn put(&mut self, x: usize, y: usize, colour: Rgb) {
        if x < self.width && y < self.height {
            let i = 3 * (y * self.width + x);
            if let Some(p) = self.data.get_mut(i..i + 3) {
                p.copy_from_slice(&colour);
            }
        }
    }

    /// Blend `colour` over `(x, y)` with opacity `alpha` ∈ [0, 1] (in sRGB
    /// space, as every drawing library does for antialiasing); signed
    /// coordinates so callers can clip shapes crossing the left/top edge.
    pub fn blend(&mut self, x: i64, y: i64, colour: Rgb, alpha: f32) {
        if x < 0 || y < 0 || alpha <= 0.0 {
            return;
        }
        let (x, y) = (x as usize, y as usize);
        if x >= self.width || y >= self.height {
            return;
        }
        let a = alpha.min(1.0);
        let i = 3 * (y * self.width + x);
        if let Some(p) = self.data.get_mut(i..i + 3) {
            for (dst, &src) in p.iter_mut().zip(&colour) {
                let v = f32::from(*dst) + (f32::from(src) - f32::from(*dst)) * a;
                *dst = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// Fill the rectangle `[x0, x0 + w) × [y0, y0 + h)`, clipped to the image.
    pub fn fill_rect(&mut self, x0: i64, y0: i64, w: usize, h: usize, colour: Rgb) {
        let xs = x0.max(0) as usize;
        let ys = y0.max(0) as usize;
        let xe = (x0 + w as i64).clamp(0, self.width as i64) as usize;
        let ye = (y0 + h as i64).clamp(0, self.height as i64) as usize;
        for y in ys..ye {
            for x in xs..xe {
                self.put(x, y, colour);
            }
        }
    }

    /// Copy `src` with its top-left corner at `(x0, y0)`, clipped to `self`.
    pub fn blit(&mut self, src: &RgbImage, x0: i64, y0: i64) {
        for sy in 0..src.height {
            let dy = y0 + sy as i64;
            if dy < 0 || dy >= self.height as i64 {
                continue;
            }
            // Clip the row once, then copy it as one slice.
            let sx0 = (-x0).max(0) as usize;
            let dx0 = (x0 + sx0 as i64) as usize;
            if sx0 >= src.width || dx0 >= self.width {
                continue;
            }
            let n = (src.width - sx0).min(self.width - dx0);
            let s = 3 * (sy * src.width + sx0);
            let d = 3 * (dy as usize * self.width + dx0);
            if let (Some(dst), Some(srow)) =
                (self.data.get_mut(d..d + 3 * n), src.data.get(s..s + 3 * n))
            {
                dst.copy_from_slice(srow);
            }
        }
    }

    /// Nearest-neighbour resize to `width × height` (crisp pixels, right
    /// for event frames and masks where interpolation would invent values).
    pub fn resize_nearest(&self, width: usize, height: usize) -> RgbImage {
        let mut out = RgbImage::new(width, height, [0, 0, 0]);
        if self.width == 0 || self.height == 0 {
            return out;
        }
        for y in 0..height {
            let sy = (y * self.height) / height.max(1);
            for x in 0..width {
                let sx = (x * self.width) / width.max(1);
                if let Some(c) = self.get(sx, sy) {
                    out.put(x, y, c);
                }
            }
        }
        out
    }
}

/// Encode `image` as an 8-bit RGB PNG (sRGB chunk set), in memory.
pub fn encode_png(image: &RgbImage) -> Result<Vec<u8>, VizError> {
    let mut out = Vec::new();
    write_png(&mut out, image)?;
    Ok(out)
}

/// Write `image` as a PNG file at `path` (created or truncated).
pub fn save_png(path: impl AsRef<Path>, image: &RgbImage) -> Result<(), VizError> {
    let path = path.as_ref();
    let io_err = |source| VizError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io_err)?;
    let mut w = std::io::BufWriter::new(file);
    write_png(&mut w, image)?;
    w.flush().map_err(io_err)
}

fn write_png<W: Write>(w: W, image: &RgbImage) -> Result<(), VizError> {
    let enc_err = |source| VizError::PngEncode {
        width: image.width,
        height: image.height,
        source,
    };
    if image.data.len() != 3 * image.width * image.height {
        return Err(VizError::invalid(
            "image",
            format!(
                "{}×{} RGB image holds {} bytes, expected {}",
                image.width,
                image.height,
                image.data.len(),
                3 * image.width * image.height
            ),
        ));
    }
    let (Ok(width), Ok(height)) = (u32::try_from(image.width), u32::try_from(image.height)) else {
        return Err(VizError::invalid(
            "image",
            format!("{}×{} is too large for PNG", image.width, image.height),
        ));
    };
    let mut enc = png::Encoder::new(w, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    let mut writer = enc.write_header().map_err(enc_err)?;
    writer.write_image_data(&image.data).map_err(enc_err)?;
    writer.finish().map_err(enc_err)
}

/// Decode a PNG (any bit depth / colour type the `png` crate reads) into
/// RGB8; alpha is dropped, grey is expanded. Used to check round trips.
pub fn decode_png(bytes: &[u8]) -> Result<RgbImage, VizError> {
    let mut dec = png::Decoder::new(std::io::Cursor::new(bytes));
    dec.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = dec.read_info()?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| VizError::invalid("png", "image too large to decode on this platform"))?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf)?;
    let (w, h) = (info.width as usize, info.height as usize);
    let channels = info.color_type.samples();
    let mut data = Vec::with_capacity(3 * w * h);
    for px in buf
        .get(..info.buffer_size())
        .unwrap_or(&[])
        .chunks_exact(channels)
    {
        match channels {
            1 | 2 => data.extend_from_slice(&[px[0], px[0], px[0]]),
            _ => data.extend_from_slice(&px[..3]),
        }
    }
    RgbImage::from_vec(w, h, data)
        .ok_or_else(|| VizError::invalid("png", format!("decoded size does not match {w}×{h}")))
}
