//! The surgeon's levers: an implant placement relative to a model's baseline, in the clinical
//! convention, and the range each is accepted over.

use crate::error::{Error, Result};

/// An implant placement relative to the model's baseline, in the clinical convention (the same
/// for a left and a right knee: "medial", "external" are the patient's).
///
/// Tibial component: positive `varus_deg` = varus tray (its medial side lower), positive
/// `slope_deg` = more posterior slope, positive `thickness_mm` = thicker insert, positive
/// `tibial_rotation_deg` = external rotation (its anterior edge turned laterally) about the
/// tray normal.
///
/// Femoral component (the model's `[implant.femoral]`): positive `femoral_rotation_deg` =
/// external rotation about the femur's long axis (the anterior flange turned laterally: the
/// posterior medial condyle moves anteriorly, the lateral one posteriorly); positive
/// `femoral_flexion_deg` = flexed (turned about the medial–lateral axis through the
/// flexion-axis centre as the femur turns in knee flexion: the distal condyles move
/// anteriorly, the posterior ones distally); positive `distal_resection_mm` = more distal
/// bone resected (the component, and the joint line in extension, moved proximally); positive
/// `posterior_resection_mm` = more posterior bone resected (the component moved anteriorly:
/// the flexion gap opens).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Variation {
    /// Varus (+) / valgus (−) tilt of the tibial component (deg).
    pub varus_deg: f64,
    /// Posterior (+) / anterior (−) slope (deg).
    pub slope_deg: f64,
    /// Insert thickness change (mm).
    pub thickness_mm: f64,
    /// External (+) / internal (−) rotation of the tibial component (deg).
    pub tibial_rotation_deg: f64,
    /// External (+) / internal (−) rotation of the femoral component (deg).
    pub femoral_rotation_deg: f64,
    /// Flexion (+) / extension (−) of the femoral component (deg).
    pub femoral_flexion_deg: f64,
    /// Distal femoral resection change (mm; + = more: joint line proximal).
    pub distal_resection_mm: f64,
    /// Posterior femoral resection change (mm; + = more: component anterior).
    pub posterior_resection_mm: f64,
    /// Implant size change in the model's size catalogue (whole steps; + = larger).
    pub size_step: f64,
    /// The model mirrored to the other knee (a left knee's file run as a right knee, or the
    /// reverse; [`crate::model`]'s `mirror`): not a lever of the table, a choice of knee.
    pub other_side: bool,
}

/// One lever of a [`Variation`]: its name (the CLI flag's and the plan file's), unit, range
/// and sign convention.
#[derive(Debug, Clone, Copy)]
pub struct Lever {
    /// The name used by flags, plan files and sweeps (`varus`, `femoral-rotation`, …).
    pub name: &'static str,
    /// The field of [`Variation`] it sets.
    pub field: &'static str,
    /// Unit (`°` or `mm`).
    pub unit: &'static str,
    /// Largest magnitude accepted.
    pub max: f64,
    /// What the positive direction means.
    pub positive: &'static str,
    /// Whether it moves the femoral component (needs `[implant.femoral]`).
    pub femoral: bool,
    /// Its values' step (0: any value in range; 1: whole steps, a catalogue's sizes).
    pub step: f64,
    get: fn(&Variation) -> f64,
    set: fn(&mut Variation, f64),
}

impl Lever {
    /// Its value in `v`.
    pub fn get(&self, v: &Variation) -> f64 {
        (self.get)(v)
    }

    /// `v` with this lever set to `x`.
    pub fn set(&self, v: &mut Variation, x: f64) {
        (self.set)(v, x)
    }

    /// The lever named `name` (one of [`Variation::LEVERS`]).
    pub fn named(name: &str) -> Option<&'static Lever> {
        Variation::LEVERS.iter().find(|l| l.name == name)
    }

    /// The levers' names, comma-separated (for errors).
    pub fn names() -> String {
        Variation::LEVERS
            .iter()
            .map(|l| l.name)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

macro_rules! lever {
    ($name:literal, $field:ident, $unit:literal, $max:expr, $femoral:expr, $pos:literal) => {
        lever!($name, $field, $unit, $max, $femoral, $pos, 0.0)
    };
    ($name:literal, $field:ident, $unit:literal, $max:expr, $femoral:expr, $pos:literal, $step:expr) => {
        Lever {
            name: $name,
            field: stringify!($field),
            unit: $unit,
            max: $max,
            positive: $pos,
            femoral: $femoral,
            step: $step,
            get: |v| v.$field,
            set: |v, x| v.$field = x,
        }
    };
}

impl Variation {
    /// Largest tilt accepted (deg).
    pub const MAX_TILT_DEG: f64 = 6.0;
    /// Largest thickness change accepted (mm).
    pub const MAX_THICKNESS_MM: f64 = 3.0;

    /// Every lever, in the order flags, CSV columns and plan files list them.
    pub const LEVERS: [Lever; 9] = [
        lever!(
            "varus",
            varus_deg,
            "°",
            6.0,
            false,
            "varus: the tray's medial side lower"
        ),
        lever!("slope", slope_deg, "°", 6.0, false, "more posterior slope"),
        lever!(
            "thickness",
            thickness_mm,
            "mm",
            3.0,
            false,
            "thicker insert"
        ),
        lever!(
            "tibial-rotation",
            tibial_rotation_deg,
            "°",
            10.0,
            false,
            "external: the tray's anterior edge turned laterally"
        ),
        lever!(
            "femoral-rotation",
            femoral_rotation_deg,
            "°",
            6.0,
            true,
            "external: the anterior flange turned laterally"
        ),
        lever!(
            "femoral-flexion",
            femoral_flexion_deg,
            "°",
            5.0,
            true,
            "flexed: the distal condyles moved anteriorly"
        ),
        lever!(
            "distal-resection",
            distal_resection_mm,
            "mm",
            3.0,
            true,
            "more distal bone resected: the component moved proximally"
        ),
        lever!(
            "posterior-resection",
            posterior_resection_mm,
            "mm",
            3.0,
            true,
            "more posterior bone resected: the component moved anteriorly"
        ),
        lever!(
            "implant-size",
            size_step,
            "",
            6.0,
            false,
            "a larger size of the implant family (the femoral component and inserts scaled alike)",
            1.0
        ),
    ];

    /// Refuses values outside each lever's range (and non-finite ones).
    pub fn validate(&self) -> Result<()> {
        for l in &Self::LEVERS {
            let (v, max, unit) = (l.get(self), l.max, l.unit);
            let sp = if unit == "mm" { " " } else { "" };
            if l.step > 0.0 && v.is_finite() && (v / l.step).fract() != 0.0 {
                return Err(Error::InvalidParameter {
                    name: l.field.into(),
                    message: format!(
                        "{v}: expected whole steps of {} (a catalogue's sizes)",
                        l.step
                    ),
                });
            }
            if !v.is_finite() || v.abs() > max {
                return Err(Error::InvalidParameter {
                    name: l.field.into(),
                    message: format!(
                        "{v}{sp}{unit} is outside the supported range −{max}{sp}{unit} … +{max}{sp}{unit}"
                    ),
                });
            }
        }
        Ok(())
    }

    /// Whether this is the baseline (every lever 0, the model's own knee).
    pub fn is_neutral(&self) -> bool {
        self.levers_neutral() && !self.other_side
    }

    /// Whether every lever of the table is 0 (the implant where the file puts it).
    pub fn levers_neutral(&self) -> bool {
        Self::LEVERS.iter().all(|l| l.get(self) == 0.0)
    }

    /// Whether it moves the femoral component.
    pub fn moves_femoral(&self) -> bool {
        Self::LEVERS.iter().any(|l| l.femoral && l.get(self) != 0.0)
    }

    /// The levers that differ from the baseline, as `varus 2°, femoral-rotation 3°` (`baseline`
    /// for none): for progress lines, errors and labels.
    pub fn describe(&self) -> String {
        let mut parts: Vec<String> = Self::LEVERS
            .iter()
            .filter(|l| l.get(self) != 0.0)
            .map(|l| {
                let sp = if l.unit == "mm" { " " } else { "" };
                format!("{} {}{sp}{}", l.name, l.get(self), l.unit)
            })
            .collect();
        if self.other_side {
            parts.push("the other knee".into());
        }
        if parts.is_empty() {
            "baseline".into()
        } else {
            parts.join(", ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lever reads and writes its own field, names are unique, and the range check
    /// names the field.
    #[test]
    fn levers_read_and_write_their_fields() {
        for (k, l) in Variation::LEVERS.iter().enumerate() {
            let mut v = Variation::default();
            l.set(&mut v, 2.0);
            assert_eq!(l.get(&v), 2.0);
            for (j, o) in Variation::LEVERS.iter().enumerate() {
                assert_eq!(o.get(&v) == 2.0, j == k, "{} vs {}", l.name, o.name);
                assert!(j == k || o.name != l.name);
            }
            assert_eq!(v.moves_femoral(), l.femoral);
            l.set(&mut v, l.max + 1.0);
            let e = v.validate().unwrap_err().to_string();
            assert!(e.contains(l.field), "{e}");
            l.set(&mut v, l.max);
            v.validate().unwrap();
        }
        let v = Variation {
            varus_deg: 2.0,
            distal_resection_mm: -1.0,
            ..Default::default()
        };
        assert_eq!(v.describe(), "varus 2°, distal-resection -1 mm");
        assert_eq!(Variation::default().describe(), "baseline");
        let half = Variation {
            size_step: 0.5,
            ..Default::default()
        };
        assert!(half
            .validate()
            .unwrap_err()
            .to_string()
            .contains("whole steps"));
    }
}
