//! Zero-load-length tuning after Guess & Razu (2017), with the decisions of physics.md:
//! during the passive flexion every bundle must become taut somewhere (force ≥ 1 N) and no
//! bundle may exceed 50 N. Each iteration runs the flexion and updates all bundles at once:
//! +1% of its initial l0 for a bundle above 50 N, −1% for one never taut; it stops when no
//! bundle changes. This is the calibration criterion, not a clinical verdict.

use super::passive_flexion::{self, FlexionOptions};
use crate::error::{Error, Result};
use crate::force::Category;
use crate::model::Model;

/// Forces that define the criterion (N).
pub const TAUT_N: f64 = 1.0;
/// Upper bound of every bundle's force (N).
pub const MAX_N: f64 = 50.0;

/// One bundle's tuning.
#[derive(Debug, Clone, PartialEq)]
pub struct BundleTuning {
    /// Bundle name.
    pub name: String,
    /// Initial zero-load length (mm).
    pub initial_mm: f64,
    /// Tuned zero-load length (mm).
    pub final_mm: f64,
    /// Change (% of the initial length).
    pub change_pct: f64,
    /// Largest force over the flexion after tuning (N).
    pub max_force_n: f64,
}

/// Result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// Flexion runs done.
    pub iterations: usize,
    /// Per bundle.
    pub bundles: Vec<BundleTuning>,
}

/// Largest force of each ligament over a flexion record (N), in the model's ligament order.
pub fn max_forces(model: &Model, record: &crate::record::Record) -> Vec<(String, f64)> {
    model
        .system
        .forces
        .iter()
        .filter(|f| f.category() == Category::Ligament)
        .map(|f| {
            let col = record.values(&format!("{}_force_N", f.name())).unwrap_or_default();
            (f.name().to_string(), col.into_iter().fold(0.0, f64::max))
        })
        .collect()
}

/// Tunes the model's zero-load lengths in place; `progress` is called after each run.
pub fn calibrate(model: &mut Model, opts: &FlexionOptions, max_iterations: usize, mut progress: impl FnMut(usize, &[(String, f64)])) -> Result<Calibration> {
    let idx: Vec<usize> = (0..model.system.forces.len()).filter(|&i| model.system.forces[i].category() == Category::Ligament).collect();
    let initial: Vec<f64> = idx.iter().map(|&i| model.system.forces[i].zero_load_length().unwrap_or(0.0)).collect();
    for it in 1..=max_iterations {
        let record = passive_flexion::run(model, opts)?;
        let forces = max_forces(model, &record);
        progress(it, &forces);
        let mut changed = false;
        for (k, &i) in idx.iter().enumerate() {
            let f = forces[k].1;
            let step = 0.01 * initial[k];
            let l0 = model.system.forces[i].zero_load_length().unwrap_or(0.0);
            if f > MAX_N {
                model.system.forces[i].set_zero_load_length(l0 + step);
                changed = true;
            } else if f < TAUT_N {
                model.system.forces[i].set_zero_load_length(l0 - step);
                changed = true;
            }
        }
        if !changed {
            let bundles = idx
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    let l0 = model.system.forces[i].zero_load_length().unwrap_or(0.0);
                    BundleTuning {
                        name: forces[k].0.clone(),
                        initial_mm: initial[k] * 1e3,
                        final_mm: l0 * 1e3,
                        change_pct: (l0 / initial[k] - 1.0) * 100.0,
                        max_force_n: forces[k].1,
                    }
                })
                .collect();
            return Ok(Calibration { iterations: it, bundles });
        }
    }
    Err(Error::Convergence {
        scenario: format!("calibration ({})", model.name),
        at: format!("iteration {max_iterations}"),
        residual: f64::NAN,
        iterations: max_iterations,
        detail: "some bundle still exceeds 50 N or never becomes taut".into(),
    })
}
