//! The objective auto-balance minimises, in newtons (each term's weight converts it):
//!
//! ```text
//! J = w_ml · rms_θ(F_med − F_lat)                                  (N)
//!   + w_over · Σ_b max(0, max_θ F_b − F_limit)                    (N of excess)
//!   + w_lift · mean_θ max(0, F_lift − min(F_med, F_lat))          (N short of F_lift)
//!   + w_gap · (|g_med − g_lat|_extension + |g_med − g_lat|_90°)    (mm; gaps under a distraction)
//!   + w_move · Σ_levers ((x − x_start) / range)²                  (dimensionless; releases' range 10 %)
//! ```
//!
//! over the passive flexion's angles θ (the model's own, 1° apart for the shipped model).
//! The defaults ([`Weights::default`]) weigh a newton of medial–lateral difference, of a
//! bundle's excess over 50 N and of a compartment's shortfall under 10 N alike (the last ×5:
//! lift-off is what a surgeon least wants), leave the gaps out (each evaluation would take two
//! more flexions) and charge 10 N for moving a lever over its whole range.

use super::criteria::Columns;
use super::plan::{Configuration, MAX_RELEASE_PCT};
use crate::model::Variation;
use crate::record::Record;
use crate::scenario::gaps::Gaps;

/// The objective's weights and limits, as a plan file's `[objective]` gives them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Weights {
    /// Weight of the medial–lateral contact force difference's RMS over the flexion (per N).
    pub ml_difference: f64,
    /// Weight of each bundle's peak force above `bundle_limit_n` (per N of excess).
    pub bundles_over: f64,
    /// The bundle force limit (N).
    pub bundle_limit_n: f64,
    /// Weight of lift-off: the mean over the flexion of the lighter compartment's shortfall
    /// under `liftoff_n` (per N).
    pub liftoff: f64,
    /// The compartment force under which the lift-off term counts (N).
    pub liftoff_n: f64,
    /// Weight of the medial–lateral gap differences in extension and at 90° (per mm).
    pub gap_difference: f64,
    /// The distraction the gaps are measured under (N a compartment).
    pub gap_distraction_n: f64,
    /// What moving one lever over its whole range from the start plan costs (N; quadratic).
    pub movement_n: f64,
}

impl Default for Weights {
    fn default() -> Self {
        Weights {
            ml_difference: 1.0,
            bundles_over: 1.0,
            bundle_limit_n: 50.0,
            liftoff: 5.0,
            liftoff_n: 10.0,
            gap_difference: 0.0,
            gap_distraction_n: 100.0,
            movement_n: 10.0,
        }
    }
}

impl Weights {
    /// Refuses negative or non-finite weights and non-positive limits: the field and why.
    pub fn check(&self) -> std::result::Result<(), (&'static str, String)> {
        for (field, v) in [
            ("ml_difference", self.ml_difference),
            ("bundles_over", self.bundles_over),
            ("liftoff", self.liftoff),
            ("gap_difference", self.gap_difference),
            ("movement_n", self.movement_n),
        ] {
            if !(v.is_finite() && (0.0..=1e6).contains(&v)) {
                return Err((field, format!("expected a weight from 0 to 1e6, found {v}")));
            }
        }
        for (field, v, max) in [
            ("bundle_limit_n", self.bundle_limit_n, 1e4),
            ("liftoff_n", self.liftoff_n, 1e4),
            ("gap_distraction_n", self.gap_distraction_n, 1000.0),
        ] {
            if !(v.is_finite() && v > 0.0 && v <= max) {
                return Err((
                    field,
                    format!("expected a force above 0 and at most {max} N, found {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// The objective's terms for one configuration (each already weighted, N) and their sum.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Terms {
    /// RMS of the medial–lateral difference (N, unweighted) …
    pub ml_rms_n: f64,
    /// … the bundles' total excess over the limit (N, unweighted) …
    pub over_limit_n: f64,
    /// … the mean lift-off shortfall (N, unweighted) …
    pub liftoff_n: f64,
    /// … the gap differences (mm, unweighted; 0 when not measured) …
    pub gap_mm: f64,
    /// … the movement from the start (dimensionless, unweighted) …
    pub movement: f64,
    /// … and the weighted sum, J (N).
    pub total: f64,
}

/// The objective of a flexion `rec` (its columns `cols`), its gaps if measured, and its
/// configuration's movement from the start ([`movement`]).
pub fn evaluate(
    w: &Weights,
    rec: &Record,
    cols: &Columns,
    gaps: Option<&Gaps>,
    movement: f64,
) -> Terms {
    let med = rec.values(&cols.medial).unwrap_or_default();
    let lat = rec.values(&cols.lateral).unwrap_or_default();
    let n = med.len().max(1) as f64;
    let ml_rms_n = (med
        .iter()
        .zip(&lat)
        .map(|(m, l)| (m - l).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let over_limit_n = cols
        .bundles
        .iter()
        .map(|b| {
            let peak = rec
                .values(&format!("{b}_force_N"))
                .unwrap_or_default()
                .into_iter()
                .fold(0.0, f64::max);
            (peak - w.bundle_limit_n).max(0.0)
        })
        .sum::<f64>();
    let liftoff_n = med
        .iter()
        .zip(&lat)
        .map(|(m, l)| (w.liftoff_n - m.min(*l)).max(0.0))
        .sum::<f64>()
        / n;
    let gap_mm = gaps.map_or(0.0, |g| {
        let (ext, flex) = g.summary();
        [ext, flex]
            .iter()
            .map(|s| s.map_or(0.0, |(m, l)| (m - l).abs()))
            .sum()
    });
    let total = w.ml_difference * ml_rms_n
        + w.bundles_over * over_limit_n
        + w.liftoff * liftoff_n
        + w.gap_difference * gap_mm
        + w.movement_n * movement;
    Terms {
        ml_rms_n,
        over_limit_n,
        liftoff_n,
        gap_mm,
        movement,
        total,
    }
}

/// How far `c` is from `start`: Σ over the levers of (change / the lever's range)², plus Σ
/// over the bundles of (release change / 10 %)².
pub fn movement(c: &Configuration, start: &Configuration) -> f64 {
    let levers: f64 = Variation::LEVERS
        .iter()
        .map(|l| ((l.get(&c.levers) - l.get(&start.levers)) / l.max).powi(2))
        .sum();
    let release =
        |m: &std::collections::BTreeMap<String, f64>, b: &str| m.get(b).copied().unwrap_or(0.0);
    let bundles: std::collections::BTreeSet<&String> = c
        .releases_pct
        .keys()
        .chain(start.releases_pct.keys())
        .collect();
    let releases: f64 = bundles
        .iter()
        .map(|b| {
            ((release(&c.releases_pct, b) - release(&start.releases_pct, b)) / MAX_RELEASE_PCT)
                .powi(2)
        })
        .sum();
    levers + releases
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each term against its hand computation on a three-row table.
    #[test]
    fn the_terms_are_their_formulas() {
        let mut r = Record::new(
            [
                "driver_deg",
                "medial_contact_N",
                "lateral_contact_N",
                "aMCL_force_N",
                "pMCL_force_N",
            ]
            .map(String::from)
            .to_vec(),
        );
        for row in [
            [5.0, 30.0, 10.0, 60.0, 1.0],
            [6.0, 20.0, 4.0, 40.0, 55.0],
            [7.0, 10.0, 10.0, 0.0, 0.0],
        ] {
            r.rows.push(row.iter().map(|v| Some(*v)).collect());
        }
        let cols = Columns {
            medial: "medial_contact_N".into(),
            lateral: "lateral_contact_N".into(),
            bundles: vec!["aMCL".into(), "pMCL".into()],
        };
        let w = Weights::default();
        let t = evaluate(&w, &r, &cols, None, 0.25);
        let rms = ((400.0f64 + 256.0 + 0.0) / 3.0).sqrt();
        assert!((t.ml_rms_n - rms).abs() < 1e-12);
        assert_eq!(t.over_limit_n, 10.0 + 5.0);
        // shortfalls under 10 N: 0, 6, 0
        assert!((t.liftoff_n - 2.0).abs() < 1e-12);
        assert!((t.total - (rms + 15.0 + 5.0 * 2.0 + 10.0 * 0.25)).abs() < 1e-12);
        let start = Configuration::default();
        let mut c = Configuration::of(Variation {
            varus_deg: 3.0,
            ..Default::default()
        });
        c.releases_pct.insert("aMCL".into(), -5.0);
        assert!((movement(&c, &start) - (0.25 + 0.25)).abs() < 1e-15);
        assert_eq!(movement(&start, &start), 0.0);
        let bad = Weights { liftoff: -1.0, ..w };
        assert_eq!(bad.check().unwrap_err().0, "liftoff");
    }
}
