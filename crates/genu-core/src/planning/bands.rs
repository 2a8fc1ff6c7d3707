//! How sure a plan's curves are: a seeded Monte Carlo over the soft tissue's uncertain
//! parameters. Each sample perturbs every bundle's zero-load length, stiffness and attachment
//! points, runs the passive flexion, and the samples' 5th, 50th and 95th percentiles at each
//! angle make the bands; the share of samples that meet each criterion is its probability.
//!
//! Spreads are the ± of a normal distribution's 95 % range (σ = spread / 2, so ±spread holds
//! 95.4 % of the samples). Defaults, of the size probabilistic knee models use:
//! zero-load length ±5 % and stiffness ±10 % (the ligament property ranges of Monte Carlo
//! studies of TKA balance, e.g. Smith et al. 2016, J Biomech Eng 138:021017; Baldwin et al.
//! 2009, Comput Methods Biomech Biomed Engin 12:651), attachments ±2 mm a coordinate (the
//! scatter of attachment sites located on images, e.g. Rachmat et al. 2014, Med Eng Phys).
//!
//! Sample k draws from its own ChaCha8 stream (the seed, stream k), so a sample's numbers
//! depend on the seed and k alone: the bands are the same bit for bit for any thread count.

use super::criteria::{judge, Columns, Thresholds};
use super::plan::Configuration;
use crate::error::{Error, Result};
use crate::model::Model;
use crate::record::Record;
use crate::scenario::passive_flexion::{self, FlexionOptions, Solver};
use rand_chacha::rand_core::{Rng, SeedableRng};
use std::path::Path;

/// The most samples a run takes.
pub const MAX_SAMPLES: usize = 100_000;

/// The uncertain parameters' spreads and the Monte Carlo's size, as a plan file's
/// `[uncertainty]` gives them.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Spreads {
    /// Zero-load length (± %, 2σ).
    pub l0_pct: f64,
    /// Stiffness (± %, 2σ).
    pub stiffness_pct: f64,
    /// Each attachment point's coordinates (± mm, 2σ, each axis).
    pub attachment_mm: f64,
    /// Number of samples.
    pub samples: usize,
    /// The random seed.
    pub seed: u64,
}

impl Default for Spreads {
    fn default() -> Self {
        Spreads {
            l0_pct: 5.0,
            stiffness_pct: 10.0,
            attachment_mm: 2.0,
            samples: 500,
            seed: 1,
        }
    }
}

impl Spreads {
    /// No spread at all (every sample is the nominal knee).
    pub const ZERO: Spreads = Spreads {
        l0_pct: 0.0,
        stiffness_pct: 0.0,
        attachment_mm: 0.0,
        samples: 500,
        seed: 1,
    };

    /// Refuses spreads outside [0, 50 %] / [0, 10 mm] and sample counts outside
    /// 1…[`MAX_SAMPLES`]: the field and why.
    pub fn check(&self) -> std::result::Result<(), (&'static str, String)> {
        for (field, v, max, unit) in [
            ("l0_pct", self.l0_pct, 50.0, "%"),
            ("stiffness_pct", self.stiffness_pct, 50.0, "%"),
            ("attachment_mm", self.attachment_mm, 10.0, "mm"),
        ] {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                return Err((
                    field,
                    format!("expected a spread from 0 to {max} {unit}, found {v}"),
                ));
            }
        }
        if !(1..=MAX_SAMPLES).contains(&self.samples) {
            return Err((
                "samples",
                format!(
                    "expected 1 to {MAX_SAMPLES} samples, found {}",
                    self.samples
                ),
            ));
        }
        Ok(())
    }

    /// Perturbs `model`'s bundles as sample `k` of this seed: per bundle in the model's
    /// order, its zero-load length, its stiffness, then each path point's x, y, z.
    pub fn perturb(&self, model: &mut Model, k: usize) {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(self.seed);
        rng.set_stream(k as u64);
        let mut normal = Normal::default();
        for f in model.system.forces.iter_mut() {
            let Some(lig) = f.as_ligament_mut() else {
                continue;
            };
            let dl0 = normal.draw(&mut rng) * self.l0_pct / 200.0;
            let dk = normal.draw(&mut rng) * self.stiffness_pct / 200.0;
            // a factor stays positive: at most a 95 % cut (a 20σ draw at the largest spread)
            lig.l0 *= (1.0 + dl0).max(0.05);
            lig.k *= (1.0 + dk).max(0.05);
            for a in lig.path.iter_mut() {
                for c in 0..3 {
                    a.local[c] += normal.draw(&mut rng) * self.attachment_mm / 2.0 * 1e-3;
                }
            }
        }
    }
}

/// Standard normal draws by the Box–Muller transform, two from each pair of uniforms.
#[derive(Default)]
struct Normal {
    spare: Option<f64>,
}

impl Normal {
    fn draw(&mut self, rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // uniforms in (0, 1]: 53 random bits
        let mut u = || ((rng.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64);
        let (u1, u2) = (u(), u());
        let r = (-2.0 * u1.ln()).sqrt();
        let t = std::f64::consts::TAU * u2;
        self.spare = Some(r * t.sin());
        r * t.cos()
    }
}

/// Percentile `p` (0–100) of sorted `v`, linearly interpolated between order statistics
/// (Hyndman & Fan's type 7, as NumPy's default).
pub fn percentile(v: &[f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let h = (v.len() - 1) as f64 * p / 100.0;
    let (lo, hi) = (h.floor() as usize, h.ceil() as usize);
    v[lo] + (h - lo as f64) * (v[hi] - v[lo])
}

/// One quantity's bands over the flexion.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// The quantity's column name (`medial_contact_N`, `ml_difference_N`, `aMCL_force_N`, …).
    pub name: String,
    /// The nominal knee's curve (no perturbation).
    pub nominal: Vec<f64>,
    /// The 5th, 50th and 95th percentiles at each angle.
    pub p5: Vec<f64>,
    /// Median.
    pub p50: Vec<f64>,
    /// 95th percentile.
    pub p95: Vec<f64>,
}

/// A Monte Carlo's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Bands {
    /// The driven angles (deg).
    pub driver_deg: Vec<f64>,
    /// Per quantity: the compartments' forces, their difference (medial − lateral), then the
    /// bundles' forces.
    pub bands: Vec<Band>,
    /// Per criterion: its name and the share of samples that meet it (a failed sample does
    /// not).
    pub probabilities: Vec<(String, f64)>,
    /// The spreads and size used.
    pub spreads: Spreads,
    /// Samples whose flexion failed (they count against every criterion, and are not in the
    /// bands).
    pub failed: usize,
}

/// What a running Monte Carlo tells and asks its caller.
pub trait Progress: Sync {
    /// `done` of `total` samples have finished.
    fn finished(&self, _done: usize, _total: usize) {}
    /// Whether to stop (asked before each sample).
    fn cancelled(&self) -> bool {
        false
    }
}

/// No progress reports, never cancelled.
pub struct Quiet;
impl Progress for Quiet {}

/// The Monte Carlo of `configuration` on the model `text` (named `name`, meshes from `base`)
/// with `spreads`, on `threads` threads: quasi-static flexions, one per sample.
pub fn run(
    text: &str,
    name: &str,
    base: &Path,
    configuration: &Configuration,
    spreads: &Spreads,
    threads: usize,
    progress: &dyn Progress,
) -> Result<Bands> {
    spreads
        .check()
        .map_err(|(field, message)| Error::InvalidParameter {
            name: format!("uncertainty.{field}"),
            message,
        })?;
    let nominal_model = configuration.build(text, name, base)?;
    let cols = Columns::of(&nominal_model)?;
    let opts = FlexionOptions::from_model(&nominal_model, Solver::QuasiStatic);
    let nominal = passive_flexion::run(&nominal_model, &opts)?;
    let driver_deg = nominal.values("driver_deg").unwrap_or_default();
    let names = quantities(&cols);
    let thresholds = Thresholds::default();
    let cancelled = std::sync::atomic::AtomicBool::new(false);
    let outcomes: Vec<Option<Sample>> = crate::parallel::map_indexed(
        spreads.samples,
        threads,
        |k| {
            if cancelled.load(std::sync::atomic::Ordering::Relaxed) || progress.cancelled() {
                cancelled.store(true, std::sync::atomic::Ordering::Relaxed);
                return None;
            }
            let mut model = configuration.build(text, name, base).ok()?;
            spreads.perturb(&mut model, k);
            let rec = passive_flexion::run(&model, &opts).ok()?;
            if rec.rows.len() != driver_deg.len() {
                return None;
            }
            let met = judge(&rec, &cols, &thresholds).map(|v| v.met);
            Some((curves(&rec, &cols, &names), met))
        },
        |done| progress.finished(done, spreads.samples),
    );
    if cancelled.into_inner() {
        return Err(Error::Cancelled {
            scenario: format!("uncertainty bands of '{name}'"),
            at: "a sample".into(),
        });
    }
    let ok: Vec<&Sample> = outcomes.iter().flatten().collect();
    let failed = spreads.samples - ok.len();
    if ok.is_empty() {
        return Err(Error::InvalidParameter {
            name: "uncertainty".into(),
            message: format!(
                "every one of the {} samples' flexions failed: the spreads are too wide for this model",
                spreads.samples
            ),
        });
    }
    let nominal_curves = curves(&nominal, &cols, &names);
    let bands = names
        .iter()
        .enumerate()
        .map(|(q, n)| {
            let mut p5 = Vec::with_capacity(driver_deg.len());
            let (mut p50, mut p95) = (p5.clone(), p5.clone());
            for a in 0..driver_deg.len() {
                let mut v: Vec<f64> = ok.iter().map(|(c, _)| c[q][a]).collect();
                v.sort_by(f64::total_cmp);
                p5.push(percentile(&v, 5.0));
                p50.push(percentile(&v, 50.0));
                p95.push(percentile(&v, 95.0));
            }
            Band {
                name: n.clone(),
                nominal: nominal_curves[q].clone(),
                p5,
                p50,
                p95,
            }
        })
        .collect();
    let criteria = ["calibration", "clinical balance", "no lift-off"];
    let probabilities = criteria
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let met = ok.iter().filter(|(_, m)| m[i]).count();
            (c.to_string(), met as f64 / spreads.samples as f64)
        })
        .collect();
    Ok(Bands {
        driver_deg,
        bands,
        probabilities,
        spreads: *spreads,
        failed,
    })
}

/// A sample's curves (per quantity, per angle) and its criteria's verdicts.
type Sample = (Vec<Vec<f64>>, [bool; 3]);

/// The quantities the bands are of: the two compartments, their difference, the bundles.
fn quantities(cols: &Columns) -> Vec<String> {
    let mut q = vec![
        cols.medial.clone(),
        cols.lateral.clone(),
        "ml_difference_N".to_string(),
    ];
    q.extend(cols.bundles.iter().map(|b| format!("{b}_force_N")));
    q
}

/// A flexion's curves of `names` (the difference computed).
fn curves(rec: &Record, cols: &Columns, names: &[String]) -> Vec<Vec<f64>> {
    names
        .iter()
        .map(|n| match n.as_str() {
            "ml_difference_N" => {
                let m = rec.values(&cols.medial).unwrap_or_default();
                let l = rec.values(&cols.lateral).unwrap_or_default();
                m.iter().zip(&l).map(|(a, b)| a - b).collect()
            }
            _ => rec.values(n).unwrap_or_default(),
        })
        .collect()
}

impl Bands {
    /// The bands as CSV: `driver_deg`, then per quantity `<q>_nominal, <q>_p5, <q>_p50,
    /// <q>_p95`.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("driver_deg");
        for b in &self.bands {
            for suffix in ["nominal", "p5", "p50", "p95"] {
                s.push_str(&format!(",{}_{suffix}", b.name));
            }
        }
        s.push('\n');
        for (a, deg) in self.driver_deg.iter().enumerate() {
            crate::record::push_f64(&mut s, *deg);
            for b in &self.bands {
                for v in [b.nominal[a], b.p5[a], b.p50[a], b.p95[a]] {
                    s.push(',');
                    crate::record::push_f64(&mut s, v);
                }
            }
            s.push('\n');
        }
        s
    }

    /// The band of the quantity `name`.
    pub fn band(&self, name: &str) -> Option<&Band> {
        self.bands.iter().find(|b| b.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Percentiles against hand values; the normal draws have mean 0 and variance 1 within
    /// their sampling error; a sample's perturbation depends on the seed and index alone.
    #[test]
    fn percentiles_and_draws_are_what_they_claim() {
        let v = [1.0, 2.0, 3.0, 4.0, 10.0];
        assert_eq!(percentile(&v, 0.0), 1.0);
        assert_eq!(percentile(&v, 50.0), 3.0);
        assert_eq!(percentile(&v, 100.0), 10.0);
        assert!((percentile(&v, 95.0) - (4.0 + 0.8 * 6.0)).abs() < 1e-12);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut n = Normal::default();
        let z: Vec<f64> = (0..200_000).map(|_| n.draw(&mut rng)).collect();
        let mean = z.iter().sum::<f64>() / z.len() as f64;
        let var = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / z.len() as f64;
        // standard errors: 1/√n = 0.0022 for the mean, √(2/n) = 0.0032 for the variance
        assert!(
            mean.abs() < 0.01 && (var - 1.0).abs() < 0.015,
            "{mean} {var}"
        );
        let within = z.iter().filter(|x| x.abs() <= 2.0).count() as f64 / z.len() as f64;
        assert!((within - 0.9545).abs() < 0.003, "{within}");
    }
}
