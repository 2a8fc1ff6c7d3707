//! Zero-load-length tuning after Guess & Razu (2017), with the decisions of physics.md:
//! during the passive flexion every bundle must become taut somewhere (force ≥ 1 N) and no
//! bundle may exceed 50 N. Each iteration runs the flexion and updates all bundles at once:
//! +1% of its initial l0 for a bundle above 50 N, −1% for one never taut; it stops when no
//! bundle changes. This is the calibration criterion, not a clinical verdict.
//!
//! The start (Guess & Razu's, thesis eq. 3): every bundle at the reference strain ε_R at the
//! first angle, `l0 = l_R / (ε_R + 1)`. genu takes l_R at the *settled* pose of the first
//! angle — the knee in equilibrium at 5°, the pose the first row of the flexion reports — not
//! at the geometric assembly (both condyles just touching), which is not in equilibrium: from
//! it the tibia slides and the bundles relax to 2.5–3.1 % instead of 3 %. As l_R depends on
//! the l0 it sets, [`reference_strain_at_start`] iterates to the fixed point.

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

/// Default reference strain ε_R of the start (physics.md: 3 % for every bundle).
pub const REFERENCE_STRAIN: f64 = 0.03;
/// The start is reached when every bundle's strain at the first angle is within this of ε_R.
pub const STRAIN_TOL: f64 = 1e-7;

/// Sets every ligament's zero-load length so that, in the settled pose of the flexion's first
/// angle, its strain is `strain` (ε_R; `l0 = l_R / (ε_R + 1)` with l_R that pose's length).
/// Iterates `l0 ← l0 (1 + ε) / (1 + ε_R)` from the model's current lengths, each step solving
/// the first angle again, until every strain is within [`STRAIN_TOL`] of ε_R; returns the
/// number of solves. Errors if the first angle does not converge, a bundle is slack there
/// (its strain says nothing about its length) or 50 steps do not reach the tolerance.
pub fn reference_strain_at_start(
    model: &mut Model,
    opts: &FlexionOptions,
    strain: f64,
    mut progress: impl FnMut(usize, f64),
) -> Result<usize> {
    if !(strain > 0.0 && strain < 0.5) {
        return Err(Error::InvalidParameter {
            name: "reference strain (1)".into(),
            message: format!(
                "{strain}: expected a value above 0 and below 0.5 (e.g. 0.03 for 3 %)"
            ),
        });
    }
    let first = FlexionOptions {
        end_deg: opts.start_deg,
        ..*opts
    };
    let idx = ligaments(model);
    const MAX_STEPS: usize = 50;
    let mut worst = f64::NAN;
    for step in 1..=MAX_STEPS {
        let record = passive_flexion::run(model, &first)?;
        worst = 0.0;
        let mut updates = Vec::with_capacity(idx.len());
        for &i in &idx {
            let f = &model.system.forces[i];
            let col = format!("{}_strain", f.name());
            let eps = record
                .values(&col)
                .and_then(|v| v.first().copied())
                .unwrap_or(f64::NAN);
            if !eps.is_finite() {
                return Err(Error::NonFinite {
                    scenario: format!("reference strain ({})", model.name),
                    at: format!("driver {}°", opts.start_deg),
                    body: format!("element '{}'", f.name()),
                    what: "strain".into(),
                });
            }
            if eps <= 0.0 {
                return Err(Error::InvalidParameter { name: format!("{}_strain (1)", f.name()), message: format!("slack at driver {}° (strain {eps:.4}): a reference strain needs a bundle that is stretched there", opts.start_deg) });
            }
            worst = f64::max(worst, (eps - strain).abs());
            updates.push((
                i,
                f.zero_load_length().unwrap_or(0.0) * (1.0 + eps) / (1.0 + strain),
            ));
        }
        progress(step, worst);
        if worst <= STRAIN_TOL {
            return Ok(step);
        }
        for (i, l0) in updates {
            model.system.forces[i].set_zero_load_length(l0);
        }
    }
    Err(Error::Convergence {
        scenario: format!("reference strain at {}° ({})", opts.start_deg, model.name),
        at: format!("step {MAX_STEPS}"),
        residual: worst,
        iterations: MAX_STEPS,
        detail: format!("the bundles' strains do not settle at {strain}"),
    })
}

/// The indices of the model's ligaments among its force elements, in order.
fn ligaments(model: &Model) -> Vec<usize> {
    (0..model.system.forces.len())
        .filter(|&i| model.system.forces[i].category() == Category::Ligament)
        .collect()
}

/// Largest force of each ligament over a flexion record (N), in the model's ligament order.
pub fn max_forces(model: &Model, record: &crate::record::Record) -> Vec<(String, f64)> {
    ligaments(model)
        .into_iter()
        .map(|i| &model.system.forces[i])
        .map(|f| {
            let col = record
                .values(&format!("{}_force_N", f.name()))
                .unwrap_or_default();
            (f.name().to_string(), col.into_iter().fold(0.0, f64::max))
        })
        .collect()
}

/// Tunes the model's zero-load lengths in place; `progress` is called after each run.
pub fn calibrate(
    model: &mut Model,
    opts: &FlexionOptions,
    max_iterations: usize,
    mut progress: impl FnMut(usize, &[(String, f64)]),
) -> Result<Calibration> {
    let idx = ligaments(model);
    let initial: Vec<f64> = idx
        .iter()
        .map(|&i| model.system.forces[i].zero_load_length().unwrap_or(0.0))
        .collect();
    let mut last: Vec<(String, f64)> = Vec::new();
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
            return Ok(Calibration {
                iterations: it,
                bundles,
            });
        }
        last = forces;
    }
    // the residual: how far the worst bundle is outside [TAUT_N, MAX_N] (N)
    let outside = |f: f64| (f - MAX_N).max(TAUT_N - f).max(0.0);
    let failing: Vec<String> = last
        .iter()
        .filter(|(_, f)| outside(*f) > 0.0)
        .map(|(n, f)| format!("{n} {f:.1} N"))
        .collect();
    let shown = failing
        .iter()
        .take(6)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    let more = if failing.len() > 6 {
        format!(" and {} more", failing.len() - 6)
    } else {
        String::new()
    };
    Err(Error::Convergence {
        scenario: format!("calibration ({})", model.name),
        at: format!("iteration {max_iterations}"),
        residual: last.iter().map(|(_, f)| outside(*f)).fold(0.0, f64::max),
        iterations: max_iterations,
        detail: format!("after the last run {} of {} bundles are outside {TAUT_N}–{MAX_N} N at their largest force over the flexion: {shown}{more}", failing.len(), last.len()),
    })
}
