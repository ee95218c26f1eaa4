//! Separable antialiased resampling of single-channel f32 images (a
//! triangle filter whose support widens with the reduction factor, like
//! PIL's antialiased bilinear). Hand-written: the only resizes needed are
//! one f32 channel to and from a network's input size, ~60 lines here,
//! against a dependency and conversions to its image types.

use blurnav_core::Image;

/// Precomputed taps for one axis: output `o` reads `taps` source indices
/// starting at `index[o * taps]` with weights summing to 1.
#[derive(Debug, Clone, Default)]
struct Axis {
    taps: usize,
    index: Vec<usize>,
    weight: Vec<f32>,
}

impl Axis {
    fn new(src: usize, dst: usize) -> Self {
        let scale = src as f64 / dst as f64;
        let support = scale.max(1.0);
        let taps = (2.0 * support).ceil() as usize + 2;
        let mut index = Vec::with_capacity(dst * taps);
        let mut weight = Vec::with_capacity(dst * taps);
        for o in 0..dst {
            let centre = (o as f64 + 0.5) * scale;
            let first = (centre - support).floor() as i64;
            let mut ws = Vec::with_capacity(taps);
            for t in 0..taps as i64 {
                let i = first + t;
                let d = ((i as f64 + 0.5) - centre).abs() / support;
                ws.push((i.clamp(0, src as i64 - 1) as usize, (1.0 - d).max(0.0)));
            }
            let total: f64 = ws.iter().map(|(_, w)| w).sum();
            for (i, w) in ws {
                index.push(i);
                weight.push((w / total) as f32);
            }
        }
        Self {
            taps,
            index,
            weight,
        }
    }

    #[inline]
    fn apply(&self, o: usize, sample: impl Fn(usize) -> f32) -> f32 {
        let range = o * self.taps..(o + 1) * self.taps;
        self.index[range.clone()]
            .iter()
            .zip(&self.weight[range])
            .map(|(&i, &w)| w * sample(i))
            .sum()
    }
}

/// A resampler from one fixed size to another; reusable, allocation-free
/// after construction.
#[derive(Debug, Clone, Default)]
pub(crate) struct Resampler {
    src: (usize, usize),
    dst: (usize, usize),
    x: Axis,
    y: Axis,
    tmp: Vec<f32>,
}

impl Resampler {
    /// From `src_w × src_h` to `dst_w × dst_h` (all ≥ 1).
    pub(crate) fn new(src_w: usize, src_h: usize, dst_w: usize, dst_h: usize) -> Self {
        Self {
            src: (src_w, src_h),
            dst: (dst_w, dst_h),
            x: Axis::new(src_w, dst_w),
            y: Axis::new(src_h, dst_h),
            tmp: vec![0.0; dst_w * src_h],
        }
    }

    /// `(width, height)` this resampler reads.
    pub(crate) fn source_size(&self) -> (usize, usize) {
        self.src
    }

    /// Resample `src` (the source size; checked by the caller) into `dst`,
    /// which is resized to the destination size.
    pub(crate) fn run(&mut self, src: &[f32], dst: &mut Image<f32>) {
        let ((sw, sh), (dw, dh)) = (self.src, self.dst);
        for y in 0..sh {
            let row = &src[y * sw..(y + 1) * sw];
            for x in 0..dw {
                self.tmp[y * dw + x] = self.x.apply(x, |i| row[i]);
            }
        }
        dst.reset(dw, dh, 0.0);
        for y in 0..dh {
            for x in 0..dw {
                dst.data[y * dw + x] = self.y.apply(y, |i| self.tmp[i * dw + x]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn preserves_constants_and_linear_ramps() {
        // Down by 2.5× and up by 3×: a constant stays constant, a ramp
        // stays a ramp in the interior (the triangle filter is symmetric).
        for (sw, dw) in [(40usize, 16usize), (8, 24)] {
            let mut r = Resampler::new(sw, 3, dw, 5);
            let src: Vec<f32> = (0..3)
                .flat_map(|_| (0..sw).map(|x| x as f32 + 0.5))
                .collect();
            let mut out = Image::default();
            r.run(&src, &mut out);
            let scale = sw as f32 / dw as f32;
            for x in 3..dw - 3 {
                let want = (x as f32 + 0.5) * scale;
                assert!(
                    (out.at(x, 2) - want).abs() < 0.02,
                    "{sw}->{dw} x={x}: {}",
                    out.at(x, 2)
                );
            }
            let mut r = Resampler::new(sw, 3, dw, 5);
            r.run(&vec![2.5; sw * 3], &mut out);
            assert!(out.data.iter().all(|v| (v - 2.5).abs() < 1e-5));
        }
    }
}
