//! An implant variation from a model's baseline, in the clinical convention, and its
//! supported range.

use crate::error::{Error, Result};

/// An implant variation from the model's baseline, in the clinical convention: positive
/// `varus_deg` = varus tray (its medial side lower), positive `slope_deg` = more posterior
/// slope, positive `thickness_mm` = thicker insert.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Variation {
    /// Varus (+) / valgus (−) tilt of the tibial component (deg).
    pub varus_deg: f64,
    /// Posterior (+) / anterior (−) slope (deg).
    pub slope_deg: f64,
    /// Insert thickness change (mm).
    pub thickness_mm: f64,
}

impl Variation {
    /// Largest tilt accepted (deg).
    pub const MAX_TILT_DEG: f64 = 6.0;
    /// Largest thickness change accepted (mm).
    pub const MAX_THICKNESS_MM: f64 = 3.0;

    /// Refuses values outside ±6° / ±3 mm (and non-finite ones).
    pub fn validate(&self) -> Result<()> {
        for (name, v, max, unit) in [
            ("varus_deg", self.varus_deg, Self::MAX_TILT_DEG, "°"),
            ("slope_deg", self.slope_deg, Self::MAX_TILT_DEG, "°"),
            (
                "thickness_mm",
                self.thickness_mm,
                Self::MAX_THICKNESS_MM,
                " mm",
            ),
        ] {
            if !v.is_finite() || v.abs() > max {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    message: format!(
                        "{v}{unit} is outside the supported range −{max}{unit} … +{max}{unit}"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Whether this is the baseline.
    pub fn is_neutral(&self) -> bool {
        self.varus_deg == 0.0 && self.slope_deg == 0.0 && self.thickness_mm == 0.0
    }
}
