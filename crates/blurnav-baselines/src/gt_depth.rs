use blurnav_core::{ConfigError, Image, ThinLens};
use serde::{Deserialize, Serialize};

use crate::error::check_image;
use crate::{BaselineError, NearBand};

/// Configuration of the `gt-depth` method (the renderer's z-depth
/// thresholded at the defocus method's near band).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GtDepthConfig {
    /// The near band: obstacle where depth < `Z_f + DoF/2`. Default
    /// f/1.6 with `c_max` = 1 px (near limit 1.6653 m with the default lens).
    pub near_band: NearBand,
}

impl GtDepthConfig {
    /// Check the band; field paths are relative (`near_band.c_max_px`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.near_band.validate().map_err(|e| e.within("near_band"))
    }
}

/// Obstacle mask from ground-truth depth: 1 where the z-depth (metres,
/// along the optical axis) is strictly below the near limit, else 0.
///
/// Depth `+∞` (no surface hit) is free. NaN is treated as an obstacle: an
/// unknown depth is the conservative case for a robot.
#[derive(Debug, Clone)]
pub struct GtDepthObstacles {
    near_limit_m: f64,
    width: usize,
    height: usize,
}

impl GtDepthObstacles {
    /// Validate `config` and fix the band for the camera `lens` (whose
    /// resolution the depth images must have).
    pub fn new(config: &GtDepthConfig, lens: &ThinLens) -> Result<Self, BaselineError> {
        config.validate()?;
        lens.validate().map_err(|e| e.within("camera"))?;
        Ok(Self {
            near_limit_m: config.near_band.near_limit_m(lens),
            width: lens.width_px as usize,
            height: lens.height_px as usize,
        })
    }

    /// The depth below which a pixel is an obstacle, metres.
    pub fn near_limit_m(&self) -> f64 {
        self.near_limit_m
    }

    /// Write the mask for `depth_m` into `mask` (resized to the camera's
    /// resolution, allocation reused). Returns the number of obstacle pixels.
    pub fn compute(
        &self,
        depth_m: &Image<f32>,
        mask: &mut Image<u8>,
    ) -> Result<usize, BaselineError> {
        check_image("depth", depth_m, self.width, self.height)?;
        mask.reset(self.width, self.height, 0);
        let limit = self.near_limit_m;
        let mut count = 0;
        for (m, &z) in mask.data.iter_mut().zip(&depth_m.data) {
            // NaN lands on the obstacle side.
            let near = z.is_nan() || f64::from(z) < limit;
            *m = u8::from(near);
            count += usize::from(near);
        }
        Ok(count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The default camera cropped to `w × h` (same 56.25 µm pixels).
    fn small_lens(w: u32, h: u32) -> ThinLens {
        ThinLens {
            width_px: w,
            height_px: h,
            sensor_width_m: f64::from(w) * 56.25e-6,
            ..ThinLens::default()
        }
    }

    #[test]
    fn band_edges_are_exact() {
        let lens = small_lens(4, 2);
        let gt = GtDepthObstacles::new(&GtDepthConfig::default(), &lens).unwrap();
        let limit = gt.near_limit_m();
        // The f32 values straddling the limit.
        let mut below = limit as f32;
        if f64::from(below) >= limit {
            below = f32::from_bits(below.to_bits() - 1);
        }
        let above = f32::from_bits(below.to_bits() + 1);
        assert!(f64::from(below) < limit && f64::from(above) >= limit);
        let depth = Image::from_vec(
            4,
            2,
            vec![below, above, 0.2, f32::INFINITY, f32::NAN, 1.5, 3.0, 100.0],
        )
        .unwrap();
        let mut mask = Image::default();
        let n = gt.compute(&depth, &mut mask).unwrap();
        assert_eq!(mask.data, vec![1, 0, 1, 0, 1, 1, 0, 0]);
        assert_eq!(n, 4);
        assert_eq!((mask.width, mask.height), (4, 2));
    }

    #[test]
    fn band_follows_config() {
        let lens = small_lens(1, 1);
        let narrow = GtDepthObstacles::new(&GtDepthConfig::default(), &lens).unwrap();
        let wide = GtDepthConfig {
            near_band: NearBand {
                c_max_px: 3.0,
                ..NearBand::default()
            },
        };
        let wide = GtDepthObstacles::new(&wide, &lens).unwrap();
        let depth = Image::new(1, 1, 1.9f32); // beyond 1.67 m, within 2.0 m
        let mut mask = Image::default();
        assert_eq!(narrow.compute(&depth, &mut mask).unwrap(), 0);
        assert_eq!(wide.compute(&depth, &mut mask).unwrap(), 1);
    }

    #[test]
    fn rejects_wrong_size_and_bad_config() {
        let gt = GtDepthObstacles::new(&GtDepthConfig::default(), &ThinLens::default()).unwrap();
        let err = gt
            .compute(&Image::new(320, 240, 1.0), &mut Image::default())
            .unwrap_err();
        assert!(err.to_string().contains("320×240"), "{err}");
        let broken = Image {
            width: 640,
            height: 480,
            data: vec![1.0f32; 5],
        };
        assert!(matches!(
            gt.compute(&broken, &mut Image::default()),
            Err(BaselineError::MalformedImage { got: 5, .. })
        ));
        let bad = GtDepthConfig {
            near_band: NearBand {
                band_f_number: 0.0,
                ..NearBand::default()
            },
        };
        match GtDepthObstacles::new(&bad, &ThinLens::default()) {
            Err(BaselineError::Config(e)) => assert_eq!(e.field, "near_band.band_f_number"),
            other => panic!("{other:?}"),
        }
        let err = toml::from_str::<GtDepthConfig>("[near_band]\nc_max = 1.0").unwrap_err();
        assert!(err.to_string().contains("c_max"), "{err}");
    }
}
