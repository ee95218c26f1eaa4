//! Antialiased shapes, markers and mask overlays on [`RgbImage`]s.
//!
//! Shapes are rasterised by coverage from the exact distance to the ideal
//! shape (a one-pixel smooth edge), which is simple, has no special cases
//! for slopes, and keeps thin lines and small circles smooth.

use blurnav_core::Image;

use crate::VizError;
use crate::rgb::{Rgb, RgbImage};

/// Coverage of a pixel whose centre lies `d` px outside a shape's edge.
fn coverage(d: f32) -> f32 {
    (0.5 - d).clamp(0.0, 1.0)
}

/// Blend `colour` over every pixel in the bounding box whose coverage the
/// signed-distance function `dist(px, py)` gives (negative inside).
fn raster(
    image: &mut RgbImage,
    bbox: (f32, f32, f32, f32),
    colour: Rgb,
    mut dist: impl FnMut(f32, f32) -> f32,
) {
    let (x0, y0, x1, y1) = bbox;
    if !(x0.is_finite() && y0.is_finite() && x1.is_finite() && y1.is_finite()) {
        return;
    }
    let xs = (x0.floor() as i64 - 1).max(0);
    let ys = (y0.floor() as i64 - 1).max(0);
    let xe = (x1.ceil() as i64 + 1).min(image.width as i64 - 1);
    let ye = (y1.ceil() as i64 + 1).min(image.height as i64 - 1);
    for py in ys..=ye {
        for px in xs..=xe {
            // Pixel (px, py) covers [px, px+1): its centre is at +0.5.
            let a = coverage(dist(px as f32 + 0.5, py as f32 + 0.5));
            if a > 0.0 {
                image.blend(px, py, colour, a);
            }
        }
    }
}

/// Distance from `(px, py)` to the segment `a`–`b`.
fn segment_distance(px: f32, py: f32, a: (f32, f32), b: (f32, f32)) -> f32 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (cx, cy) = (a.0 + t * dx, a.1 + t * dy);
    ((px - cx).powi(2) + (py - cy).powi(2)).sqrt()
}

/// A line from `(x0, y0)` to `(x1, y1)` (pixel coordinates: the centre of
/// pixel (i, j) is (i + 0.5, j + 0.5)), `thickness_px` wide, round caps.
pub fn draw_line(
    image: &mut RgbImage,
    from: (f32, f32),
    to: (f32, f32),
    colour: Rgb,
    thickness_px: f32,
) {
    let r = thickness_px.max(0.0) / 2.0;
    let bbox = (
        from.0.min(to.0) - r,
        from.1.min(to.1) - r,
        from.0.max(to.0) + r,
        from.1.max(to.1) + r,
    );
    raster(image, bbox, colour, |px, py| {
        segment_distance(px, py, from, to) - r
    });
}

/// A polyline through `points`, `thickness_px` wide. Joints are drawn once
/// (the union of the segments), so translucent colours would not double up.
pub fn draw_polyline(image: &mut RgbImage, points: &[(f32, f32)], colour: Rgb, thickness_px: f32) {
    if points.len() == 1 {
        draw_line(image, points[0], points[0], colour, thickness_px);
        return;
    }
    for w in points.windows(2) {
        draw_line(image, w[0], w[1], colour, thickness_px);
    }
}

/// A filled disc of radius `radius_px` centred at `(cx, cy)`.
pub fn fill_circle(image: &mut RgbImage, cx: f32, cy: f32, radius_px: f32, colour: Rgb) {
    let r = radius_px.max(0.0);
    raster(image, (cx - r, cy - r, cx + r, cy + r), colour, |px, py| {
        ((px - cx).powi(2) + (py - cy).powi(2)).sqrt() - r
    });
}

/// A ring of radius `radius_px` (to the middle of the stroke), `thickness_px` wide.
pub fn draw_circle(
    image: &mut RgbImage,
    cx: f32,
    cy: f32,
    radius_px: f32,
    colour: Rgb,
    thickness_px: f32,
) {
    let h = thickness_px.max(0.0) / 2.0;
    let r = radius_px.max(0.0) + h;
    raster(image, (cx - r, cy - r, cx + r, cy + r), colour, |px, py| {
        (((px - cx).powi(2) + (py - cy).powi(2)).sqrt() - radius_px).abs() - h
    });
}

/// A rectangle outline `[x, x + w] × [y, y + h]`, `thickness_px` wide.
pub fn draw_rect(
    image: &mut RgbImage,
    x: f32,
    y: f32,
    w: f32,
    h: f32,
    colour: Rgb,
    thickness_px: f32,
) {
    let c = [(x, y), (x + w, y), (x + w, y + h), (x, y + h), (x, y)];
    draw_polyline(image, &c, colour, thickness_px);
}

/// The shape of a marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MarkerShape {
    /// A ring with four ticks pointing at its centre, the centre left clear
    /// so the marked pixel stays visible (the free-space target).
    #[default]
    Crosshair,
    /// A ring.
    Circle,
    /// A filled disc.
    Dot,
    /// A diagonal cross "×" (collisions).
    Cross,
    /// An upright cross "+".
    Plus,
}

/// How a marker looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerStyle {
    /// Shape; default crosshair.
    pub shape: MarkerShape,
    /// Colour; default cyan (reads on inferno, grey and black).
    pub colour: Rgb,
    /// Radius of the marker in px; default 10.
    pub size_px: f32,
    /// Stroke width in px; default 2.
    pub thickness_px: f32,
    /// A halo drawn first, `thickness_px + 2` wide, so the marker reads
    /// on any background; default black. `None`: no halo.
    pub outline: Option<Rgb>,
}

impl Default for MarkerStyle {
    fn default() -> Self {
        Self {
            shape: MarkerShape::Crosshair,
            colour: [0, 230, 255],
            size_px: 10.0,
            thickness_px: 2.0,
            outline: Some([0, 0, 0]),
        }
    }
}

impl MarkerStyle {
    /// A crosshair in `colour` (other fields default).
    pub fn crosshair(colour: Rgb) -> Self {
        Self {
            colour,
            ..Self::default()
        }
    }

    /// A ring in `colour` of radius `size_px`.
    pub fn circle(colour: Rgb, size_px: f32) -> Self {
        Self {
            shape: MarkerShape::Circle,
            colour,
            size_px,
            ..Self::default()
        }
    }

    /// A × in `colour` of half-width `size_px`.
    pub fn cross(colour: Rgb, size_px: f32) -> Self {
        Self {
            shape: MarkerShape::Cross,
            colour,
            size_px,
            thickness_px: 3.0,
            ..Self::default()
        }
    }
}

/// Draw a marker centred on `(x, y)` in pixel coordinates, where pixel
/// (i, j) spans [i, i + 1) × [j, j + 1): `x = i + 0.5` centres it on pixel i.
pub fn draw_marker(image: &mut RgbImage, x: f32, y: f32, style: MarkerStyle) {
    if let Some(halo) = style.outline {
        draw_marker_pass(image, x, y, style, halo, style.thickness_px + 2.0);
    }
    draw_marker_pass(image, x, y, style, style.colour, style.thickness_px);
}

fn draw_marker_pass(
    image: &mut RgbImage,
    x: f32,
    y: f32,
    style: MarkerStyle,
    colour: Rgb,
    th: f32,
) {
    let r = style.size_px.max(1.0);
    match style.shape {
        MarkerShape::Crosshair => {
            draw_circle(image, x, y, r, colour, th);
            let (a, b) = (0.35 * r, 1.6 * r);
            draw_line(image, (x - b, y), (x - a, y), colour, th);
            draw_line(image, (x + a, y), (x + b, y), colour, th);
            draw_line(image, (x, y - b), (x, y - a), colour, th);
            draw_line(image, (x, y + a), (x, y + b), colour, th);
        }
        MarkerShape::Circle => draw_circle(image, x, y, r, colour, th),
        MarkerShape::Dot => fill_circle(image, x, y, r + (th - style.thickness_px) / 2.0, colour),
        MarkerShape::Cross => {
            draw_line(image, (x - r, y - r), (x + r, y + r), colour, th);
            draw_line(image, (x - r, y + r), (x + r, y - r), colour, th);
        }
        MarkerShape::Plus => {
            draw_line(image, (x - r, y), (x + r, y), colour, th);
            draw_line(image, (x, y - r), (x, y + r), colour, th);
        }
    }
}

fn check_same_size(image: &RgbImage, mask: &Image<u8>) -> Result<(), VizError> {
    if mask.width != image.width
        || mask.height != image.height
        || mask.data.len() != mask.width * mask.height
    {
        return Err(VizError::invalid(
            "mask",
            format!(
                "mask is {}×{} ({} values), image is {}×{}",
                mask.width,
                mask.height,
                mask.data.len(),
                image.width,
                image.height
            ),
        ));
    }
    Ok(())
}

/// Tint every pixel where `mask` is non-zero with `colour` at opacity
/// `alpha` (0–1). The mask must have the image's size.
pub fn overlay_mask(
    image: &mut RgbImage,
    mask: &Image<u8>,
    colour: Rgb,
    alpha: f32,
) -> Result<(), VizError> {
    check_same_size(image, mask)?;
    let a = alpha.clamp(0.0, 1.0);
    for (i, &m) in mask.data.iter().enumerate() {
        if m != 0 {
            image.blend((i % mask.width) as i64, (i / mask.width) as i64, colour, a);
        }
    }
    Ok(())
}

/// Paint the boundary of the mask's non-zero region (pixels set whose
/// 4-neighbour is unset or off the image) in `colour`, so a region reads
/// without hiding what is under it.
pub fn outline_mask(image: &mut RgbImage, mask: &Image<u8>, colour: Rgb) -> Result<(), VizError> {
    check_same_size(image, mask)?;
    let (w, h) = (mask.width, mask.height);
    let set = |x: i64, y: i64| -> bool {
        x >= 0
            && y >= 0
            && (x as usize) < w
            && (y as usize) < h
            && mask
                .data
                .get(y as usize * w + x as usize)
                .is_some_and(|&m| m != 0)
    };
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            if set(x, y) && !(set(x - 1, y) && set(x + 1, y) && set(x, y - 1) && set(x, y + 1)) {
                image.put(x as usize, y as usize, colour);
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHITE: Rgb = [255; 3];
    const RED: Rgb = [255, 0, 0];

    #[test]
    fn disc_is_where_it_should_be_with_right_area() {
        let mut img = RgbImage::new(64, 64, [0; 3]);
        fill_circle(&mut img, 30.0, 20.0, 8.0, WHITE);
        assert_eq!(img.get(29, 19), Some(WHITE));
        assert_eq!(img.get(30, 30), Some([0; 3]));
        // Coverage-weighted area ≈ π r².
        let area: f32 = img.data.chunks(3).map(|c| f32::from(c[0]) / 255.0).sum();
        let want = std::f32::consts::PI * 64.0;
        assert!((area - want).abs() / want < 0.01, "{area} vs {want}");
    }

    #[test]
    fn marker_at_given_pixel() {
        let mut img = RgbImage::new(80, 60, [0; 3]);
        let style = MarkerStyle {
            outline: None,
            ..MarkerStyle::crosshair(RED)
        };
        draw_marker(&mut img, 40.5, 25.5, style);
        // Ring passes 10 px to each side of the centre pixel, centre clear.
        for (x, y) in [(50, 25), (30, 25), (40, 15), (40, 35)] {
            assert_eq!(img.get(x, y).map(|c| c[0] > 200), Some(true), "({x},{y})");
        }
        assert_eq!(img.get(40, 25), Some([0; 3]));
        // Symmetric about the centre pixel.
        for dx in 0..20 {
            assert_eq!(img.get(40 + dx, 25), img.get(40 - dx, 25), "dx={dx}");
        }
    }

    #[test]
    fn cross_marks_diagonals() {
        let mut img = RgbImage::new(40, 40, [0; 3]);
        draw_marker(&mut img, 20.5, 20.5, MarkerStyle::cross(RED, 6.0));
        assert_eq!(img.get(20, 20), Some(RED));
        assert_eq!(img.get(24, 24), Some(RED));
        assert_eq!(img.get(24, 16), Some(RED));
        assert_eq!(img.get(20, 26), Some([0; 3]));
    }

    #[test]
    fn line_thickness_and_extent() {
        let mut img = RgbImage::new(50, 20, [0; 3]);
        draw_line(&mut img, (5.0, 10.0), (45.0, 10.0), WHITE, 4.0);
        let col: Vec<u8> = (0..20)
            .map(|y| img.get(25, y).map_or(0, |c| c[0]))
            .collect();
        let covered: f32 = col.iter().map(|&v| f32::from(v) / 255.0).sum();
        assert!((covered - 4.0).abs() < 0.05, "{covered}");
        assert_eq!(img.get(2, 10), Some([0; 3]));
    }

    #[test]
    fn mask_overlay_and_size_check() {
        let mut img = RgbImage::new(4, 2, [0; 3]);
        let mut mask = Image::new(4, 2, 0u8);
        mask.data[5] = 1;
        overlay_mask(&mut img, &mask, [200, 100, 0], 0.5).unwrap_or(());
        assert_eq!(img.get(1, 1), Some([100, 50, 0]));
        assert_eq!(img.get(0, 0), Some([0; 3]));
        let bad = Image::new(3, 2, 0u8);
        let err = overlay_mask(&mut img, &bad, RED, 1.0);
        assert!(matches!(err, Err(VizError::Invalid { .. })));
        assert!(
            err.err()
                .map(|e| e.to_string())
                .unwrap_or_default()
                .contains("3×2")
        );
    }

    #[test]
    fn mask_outline_leaves_interior() {
        let mut img = RgbImage::new(7, 7, [0; 3]);
        let mut mask = Image::new(7, 7, 0u8);
        for y in 1..6 {
            for x in 1..6 {
                mask.data[y * 7 + x] = 255;
            }
        }
        outline_mask(&mut img, &mask, RED).unwrap_or(());
        assert_eq!(img.get(1, 3), Some(RED));
        assert_eq!(img.get(3, 3), Some([0; 3]));
        assert_eq!(img.get(0, 0), Some([0; 3]));
    }
}
