//! The criteria a plan is judged by, on one passive flexion's table:
//!
//! * **calibration** (Guess & Razu 2017, the thesis's): every bundle taut (≥ 1 N) somewhere
//!   over the flexion and none above 50 N;
//! * **clinical balance**: the medial–lateral contact force difference under 67 N (≈ 15 lbf)
//!   at 10°, 45° and 90° (the driven angle; docs/validation.md);
//! * **no lift-off**: both compartments carry at least 1 N at every angle.
//!
//! These are the checks the app's summary shows, the Monte Carlo's probabilities count and
//! auto-balance reports on.

use crate::error::{Error, Result};
use crate::model::Model;
use crate::record::Record;

/// The criteria's thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Thresholds {
    /// A bundle counts as taut at this force (N).
    pub taut_n: f64,
    /// No bundle above this force (N).
    pub max_bundle_n: f64,
    /// The medial–lateral difference stays under this (N) at [`Thresholds::balance_at_deg`].
    pub max_ml_difference_n: f64,
    /// The driven angles the balance is read at (deg).
    pub balance_at_deg: [f64; 3],
    /// A compartment under this force (N) has lifted off.
    pub liftoff_n: f64,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            taut_n: 1.0,
            max_bundle_n: 50.0,
            max_ml_difference_n: 67.0,
            balance_at_deg: [10.0, 45.0, 90.0],
            liftoff_n: 1.0,
        }
    }
}

/// Which columns of a flexion table the criteria read: the compartments' contact forces and
/// the bundles' forces.
#[derive(Debug, Clone, PartialEq)]
pub struct Columns {
    /// The medial compartment's contact force column (`<contact>_contact_N`).
    pub medial: String,
    /// The lateral compartment's.
    pub lateral: String,
    /// The bundles' names (their columns are `<bundle>_force_N`).
    pub bundles: Vec<String>,
}

impl Columns {
    /// The columns of `model`'s flexion: its contacts named with `medial` and `lateral`, and
    /// its bundles; refused, saying why, for a model without the two compartments.
    pub fn of(model: &Model) -> Result<Columns> {
        let find = |side: &str| {
            model
                .system
                .forces
                .iter()
                .find(|f| {
                    f.category() == crate::force::Category::Contact && f.name().contains(side)
                })
                .map(|f| format!("{}_contact_N", f.name()))
        };
        match (find("medial"), find("lateral")) {
            (Some(medial), Some(lateral)) => Ok(Columns {
                medial,
                lateral,
                bundles: super::plan::bundles(model),
            }),
            _ => Err(Error::InvalidParameter {
                name: "planning".into(),
                message: format!(
                    "model '{}' needs a contact named with 'medial' and one with 'lateral' (its compartments) to be planned on",
                    model.name
                ),
            }),
        }
    }
}

/// One criterion's verdict and the number that decided it.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Verdict {
    /// The criterion (`calibration`, `clinical balance`, `no lift-off`).
    pub name: &'static str,
    /// Whether the flexion meets it.
    pub met: bool,
    /// What decided it, with numbers and units (the worst case).
    pub detail: String,
}

/// The three criteria's verdicts on `rec`.
pub fn judge(rec: &Record, cols: &Columns, t: &Thresholds) -> [Verdict; 3] {
    let drv = rec.values("driver_deg").unwrap_or_default();
    let med = rec.values(&cols.medial).unwrap_or_default();
    let lat = rec.values(&cols.lateral).unwrap_or_default();
    // calibration: the worst bundle
    let mut calibration = (true, String::from("every bundle taut and within the limit"));
    let mut worst_over = 0.0f64;
    for b in &cols.bundles {
        let f = rec.values(&format!("{b}_force_N")).unwrap_or_default();
        let peak = f.iter().copied().fold(0.0, f64::max);
        if peak > t.max_bundle_n && peak - t.max_bundle_n > worst_over {
            worst_over = peak - t.max_bundle_n;
            calibration = (
                false,
                format!("{b} reaches {peak:.1} N (limit {:.0} N)", t.max_bundle_n),
            );
        } else if peak < t.taut_n && calibration.0 {
            calibration = (
                false,
                format!(
                    "{b} never taut (peak {peak:.2} N, taut at {:.0} N)",
                    t.taut_n
                ),
            );
        }
    }
    // clinical balance: the largest difference at the reading angles
    let mut balance = (true, String::new());
    let mut largest = -1.0;
    for deg in t.balance_at_deg {
        let Some(i) = drv.iter().position(|&x| (x - deg).abs() < 1e-9) else {
            continue;
        };
        let d = (med[i] - lat[i]).abs();
        if d > largest {
            largest = d;
            balance = (
                d < t.max_ml_difference_n,
                format!(
                    "largest medial–lateral difference {d:.1} N at {deg:.0}° (limit {:.0} N)",
                    t.max_ml_difference_n
                ),
            );
        }
    }
    if largest < 0.0 {
        balance = (false, "the flexion has none of the reading angles".into());
    }
    // lift-off: the first angle a compartment is under the threshold
    let lift = drv
        .iter()
        .zip(med.iter().zip(&lat))
        .find(|(_, (m, l))| m.min(**l) < t.liftoff_n);
    let liftoff = match lift {
        None => (
            true,
            format!("both compartments ≥ {:.0} N throughout", t.liftoff_n),
        ),
        Some((a, (m, l))) => (
            false,
            format!(
                "the {} compartment lifts off at {a:.0}° ({:.2} N)",
                if m < l { "medial" } else { "lateral" },
                m.min(*l)
            ),
        ),
    };
    [
        Verdict {
            name: "calibration",
            met: calibration.0,
            detail: calibration.1,
        },
        Verdict {
            name: "clinical balance",
            met: balance.0,
            detail: balance.1,
        },
        Verdict {
            name: "no lift-off",
            met: liftoff.0,
            detail: liftoff.1,
        },
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(rows: &[[f64; 4]]) -> Record {
        let mut r = Record::new(
            [
                "driver_deg",
                "medial_contact_N",
                "lateral_contact_N",
                "aMCL_force_N",
            ]
            .map(String::from)
            .to_vec(),
        );
        r.rows = rows
            .iter()
            .map(|x| x.iter().map(|v| Some(*v)).collect())
            .collect();
        r
    }

    fn cols() -> Columns {
        Columns {
            medial: "medial_contact_N".into(),
            lateral: "lateral_contact_N".into(),
            bundles: vec!["aMCL".into()],
        }
    }

    /// Each criterion flips where its threshold is crossed, and says by what.
    #[test]
    fn each_criterion_flips_at_its_threshold() {
        let t = Thresholds::default();
        let ok = record(&[
            [10.0, 60.0, 10.0, 30.0],
            [45.0, 40.0, 20.0, 50.0],
            [90.0, 20.0, 20.0, 2.0],
        ]);
        let v = judge(&ok, &cols(), &t);
        assert!(v.iter().all(|v| v.met), "{v:?}");
        assert_eq!(
            v[1].detail,
            "largest medial–lateral difference 50.0 N at 10° (limit 67 N)"
        );
        let bad = record(&[
            [10.0, 77.5, 10.0, 50.5],
            [45.0, 40.0, 0.5, 3.0],
            [90.0, 20.0, 20.0, 2.0],
        ]);
        let v = judge(&bad, &cols(), &t);
        assert!(v.iter().all(|v| !v.met), "{v:?}");
        assert_eq!(v[0].detail, "aMCL reaches 50.5 N (limit 50 N)");
        assert_eq!(
            v[1].detail,
            "largest medial–lateral difference 67.5 N at 10° (limit 67 N)"
        );
        assert_eq!(
            v[2].detail,
            "the lateral compartment lifts off at 45° (0.50 N)"
        );
        let slack = record(&[
            [10.0, 60.0, 10.0, 0.5],
            [45.0, 40.0, 20.0, 0.9],
            [90.0, 20.0, 20.0, 0.0],
        ]);
        assert_eq!(
            judge(&slack, &cols(), &t)[0].detail,
            "aMCL never taut (peak 0.90 N, taut at 1 N)"
        );
    }
}
