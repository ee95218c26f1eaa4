use blurnav_core::{ConfigError, ThinLens, check_positive};
use serde::{Deserialize, Serialize};

/// The near band every baseline marks as obstacle: depths (along the
/// optical axis) nearer than `Z_f + DoF/2`, where the depth of field is the
/// one the *defocus* method sees (paper Eq. 1, `DoF ≈ 2·N·Z_f²·c_max/f²`).
///
/// Focal length, focus distance and pixel pitch come from the camera lens
/// passed in; the f-number and the acceptable blur are set here, so a
/// baseline rendered at f/22 still uses the f/1.6 band. With the defaults
/// (35 mm, Z_f = 1.5 m, 56.25 µm pixels) the near limit is 1.6653 m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NearBand {
    /// f-number whose depth of field defines the band (dimensionless).
    /// Default 1.6, the defocus method's aperture.
    pub band_f_number: f64,
    /// Acceptable blur `c_max`, pixels (circle-of-confusion diameter).
    /// Default 1.0.
    pub c_max_px: f64,
}

impl Default for NearBand {
    fn default() -> Self {
        Self {
            band_f_number: 1.6,
            c_max_px: 1.0,
        }
    }
}

impl NearBand {
    /// Both fields finite and > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("band_f_number", self.band_f_number)?;
        check_positive("c_max_px", self.c_max_px)
    }

    /// `Z_f + DoF/2` in metres for the camera `lens` (its focal length,
    /// focus distance and pixel pitch, this band's f-number and `c_max`).
    pub fn near_limit_m(&self, lens: &ThinLens) -> f64 {
        let band_lens = lens.with_f_number(self.band_f_number);
        lens.focus_distance_m + band_lens.depth_of_field_m(self.c_max_px) / 2.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_limit_matches_design() {
        let limit = NearBand::default().near_limit_m(&ThinLens::default());
        // DoF(1 px, f/1.6) = 2·1.6·1.5²·56.25e-6/0.035² = 0.33061 m.
        let want = 1.5 + 2.0 * 1.6 * 2.25 * 56.25e-6 / (0.035f64 * 0.035) / 2.0;
        assert!((limit - want).abs() < 1e-12, "{limit} vs {want}");
        // The camera's own f-number does not move the band.
        let pinhole = ThinLens::default().with_f_number(22.0);
        assert_eq!(NearBand::default().near_limit_m(&pinhole), limit);
        // A wider blur tolerance widens it linearly.
        let wide = NearBand {
            c_max_px: 2.0,
            ..NearBand::default()
        };
        let dof = 2.0 * (limit - 1.5);
        assert!((wide.near_limit_m(&pinhole) - (1.5 + dof)).abs() < 1e-12);
    }

    #[test]
    fn validation_names_the_field() {
        let bad = NearBand {
            c_max_px: -1.0,
            ..NearBand::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "c_max_px");
        let bad = NearBand {
            band_f_number: f64::NAN,
            ..NearBand::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "band_f_number");
    }
}
