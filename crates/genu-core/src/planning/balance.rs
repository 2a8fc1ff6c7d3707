//! Auto-balance: the configuration, within the levers (and releases) the surgeon lets move and
//! their ranges, that minimises the [`objective`](super::objective) — by Nelder–Mead
//! (argmin's), each evaluation a quasi-static passive flexion of the configured model.
//!
//! The levers move within their ranges: the simplex may step outside, where the cost is
//! that of the nearest point inside plus a steep quadratic penalty, so the optimum found is
//! always a plan the ranges allow. A configuration whose flexion fails costs 10⁹ N (counted,
//! reported). The optimum is rounded to what a surgeon can set (0.1°, 0.1 mm, 0.1 %) and
//! evaluated there: that is the proposal. The start simplex: the start plan and, per free lever, a step of a fifth of its
//! range (inwards from a bound).

use super::criteria::{judge, Columns, Thresholds, Verdict};
use super::objective::{evaluate, movement, Terms, Weights};
use super::plan::{Configuration, MAX_RELEASE_PCT};
use crate::error::{Error, Result};
use crate::model::{Catalogue, Lever, Model};
use crate::record::Record;
use crate::scenario::passive_flexion::{self, FlexionOptions, Solver};
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

/// What a free variable moves: a lever, or a bundle's release.
#[derive(Debug, Clone)]
pub enum Knob {
    /// One of [`Variation::LEVERS`].
    Lever(&'static Lever),
    /// A bundle's zero-load length change (%), by name.
    Release(String),
}

impl PartialEq for Knob {
    fn eq(&self, other: &Knob) -> bool {
        match (self, other) {
            (Knob::Lever(a), Knob::Lever(b)) => a.name == b.name,
            (Knob::Release(a), Knob::Release(b)) => a == b,
            _ => false,
        }
    }
}

/// A free variable and the range it may take (its unit's: °, mm or %).
#[derive(Debug, Clone, PartialEq)]
pub struct Free {
    /// What it moves.
    pub knob: Knob,
    /// Lowest value.
    pub lo: f64,
    /// Highest value.
    pub hi: f64,
}

impl Free {
    /// Parses a list such as `varus,slope=-2:2,release:aMCL=-5:5`: lever names
    /// ([`Lever::names`]) or `release:<bundle>`, each with an optional `=lo:hi` within its
    /// full range (default: the full range; a release's is ±10 %).
    pub fn parse_list(s: &str) -> Result<Vec<Free>> {
        let bad = |item: &str, why: String| Error::InvalidParameter {
            name: format!("free '{item}'"),
            message: why,
        };
        let mut out: Vec<Free> = Vec::new();
        for item in s.split(',').map(str::trim).filter(|x| !x.is_empty()) {
            let (what, range) = match item.split_once('=') {
                Some((w, r)) => (w.trim(), Some(r.trim())),
                None => (item, None),
            };
            let (knob, max, unit) = match what.strip_prefix("release:") {
                Some(bundle) if !bundle.is_empty() => {
                    (Knob::Release(bundle.to_string()), MAX_RELEASE_PCT, "%")
                }
                Some(_) => {
                    return Err(bad(
                        item,
                        "expected release:<bundle>, e.g. release:aMCL".into(),
                    ))
                }
                None => {
                    let l = Lever::named(what).ok_or_else(|| {
                        bad(
                            item,
                            format!("expected a lever ({}) or release:<bundle>", Lever::names()),
                        )
                    })?;
                    (Knob::Lever(l), l.max, l.unit)
                }
            };
            let (lo, hi) = match range {
                None => (-max, max),
                Some(r) => {
                    let parsed = r.split_once(':').and_then(|(a, b)| {
                        Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?))
                    });
                    let Some((lo, hi)) = parsed else {
                        return Err(bad(
                            item,
                            format!("expected {what}=lo:hi, e.g. {what}=-2:2"),
                        ));
                    };
                    if !(lo.is_finite() && hi.is_finite() && lo < hi && lo >= -max && hi <= max) {
                        return Err(bad(
                            item,
                            format!(
                                "expected lo < hi within −{max} … +{max} {unit}, got {lo} … {hi}"
                            ),
                        ));
                    }
                    (lo, hi)
                }
            };
            if out.iter().any(|f| f.knob == knob) {
                return Err(bad(item, "given twice".into()));
            }
            out.push(Free { knob, lo, hi });
        }
        if out.is_empty() {
            return Err(bad(
                s,
                format!("name at least one lever to move ({})", Lever::names()),
            ));
        }
        Ok(out)
    }

    /// Its name (`varus`, `release:aMCL`).
    pub fn name(&self) -> String {
        match &self.knob {
            Knob::Lever(l) => l.name.to_string(),
            Knob::Release(b) => format!("release:{b}"),
        }
    }

    fn get(&self, c: &Configuration) -> f64 {
        match &self.knob {
            Knob::Lever(l) => l.get(&c.levers),
            Knob::Release(b) => c.releases_pct.get(b).copied().unwrap_or(0.0),
        }
    }

    fn set(&self, c: &mut Configuration, x: f64) {
        match &self.knob {
            Knob::Lever(l) => l.set(&mut c.levers, x),
            Knob::Release(b) => {
                c.releases_pct.insert(b.clone(), x);
            }
        }
    }
}

/// A configuration evaluated: its flexion, objective and verdicts.
#[derive(Debug, Clone)]
pub struct Evaluated {
    /// The configuration.
    pub configuration: Configuration,
    /// Its flexion's table.
    pub record: Record,
    /// Its objective's terms.
    pub terms: Terms,
    /// Its criteria's verdicts.
    pub verdicts: [Verdict; 3],
}

/// Auto-balance's answer: where it started, what it proposes, and what it took.
#[derive(Debug, Clone)]
pub struct Proposal {
    /// The start plan.
    pub start: Evaluated,
    /// The proposed plan.
    pub proposed: Evaluated,
    /// Objective evaluations (flexions) run.
    pub evaluations: usize,
    /// Of those, flexions that failed.
    pub failed: usize,
}

impl Proposal {
    /// The criteria the proposal does not meet: no configuration the optimiser found within
    /// the ranges meets them (empty when it meets all).
    pub fn unmet(&self) -> Vec<&Verdict> {
        self.proposed.verdicts.iter().filter(|v| !v.met).collect()
    }
}

/// The settings of one balance.
pub struct Settings<'a> {
    /// What moves, and within what.
    pub free: &'a [Free],
    /// The objective's weights.
    pub weights: Weights,
    /// Most objective evaluations (flexions).
    pub max_evaluations: usize,
}

/// The model file and the start plan a balance is of.
pub struct Problem<'a> {
    /// The model's text.
    pub text: &'a str,
    /// Its name in messages.
    pub name: &'a str,
    /// Its meshes' folder.
    pub base: &'a Path,
    /// The surgeon's current plan.
    pub start: &'a Configuration,
}

/// Evaluates one configuration of `p` under `w`: a quasi-static flexion (and the gaps when
/// their weight is not 0).
pub fn evaluate_configuration(p: &Problem, w: &Weights, c: &Configuration) -> Result<Evaluated> {
    evaluate_built(p, w, c, c.build(p.text, p.name, p.base)?)
}

/// As [`evaluate_configuration`], on `c`'s model already built.
fn evaluate_built(p: &Problem, w: &Weights, c: &Configuration, model: Model) -> Result<Evaluated> {
    let cols = Columns::of(&model)?;
    let record = passive_flexion::run(
        &model,
        &FlexionOptions::from_model(&model, Solver::QuasiStatic),
    )?;
    let gaps = if w.gap_difference > 0.0 {
        Some(crate::scenario::gaps::run(
            &|| c.build(p.text, p.name, p.base),
            w.gap_distraction_n,
        )?)
    } else {
        None
    };
    let terms = evaluate(w, &record, &cols, gaps.as_ref(), movement(c, p.start));
    let verdicts = judge(&record, &cols, &Thresholds::default());
    Ok(Evaluated {
        configuration: c.clone(),
        record,
        terms,
        verdicts,
    })
}

/// The cost of a point of the simplex (one value per free variable).
struct Cost<'a> {
    problem: &'a Problem<'a>,
    catalogue: &'a Catalogue,
    settings: &'a Settings<'a>,
    evaluations: &'a AtomicUsize,
    failed: &'a AtomicUsize,
}

/// The configuration of a simplex point `x` (one value per free variable) from `start`,
/// clamped into the ranges, and its distance outside them (Σ (excess / range)²).
fn clamped(
    start: &Configuration,
    free: &[Free],
    catalogue: &Catalogue,
    x: &[f64],
) -> (Configuration, f64) {
    let mut c = start.clone();
    let mut outside = 0.0;
    for (f, &v) in free.iter().zip(x) {
        let mut inside = v.clamp(f.lo, f.hi);
        outside += ((v - inside) / (f.hi - f.lo)).powi(2);
        if let Knob::Lever(l) = &f.knob {
            // a discrete lever takes the catalogue's value nearest the simplex's
            if l.step > 0.0 {
                inside = (inside / l.step).round() * l.step;
            }
            inside = catalogue.nearest(l.field, inside);
        }
        f.set(&mut c, inside);
    }
    (c, outside)
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let (c, outside) = clamped(self.problem.start, self.settings.free, self.catalogue, x);
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let j = match evaluate_configuration(self.problem, &self.settings.weights, &c) {
            Ok(e) => e.terms.total,
            Err(_) => {
                self.failed.fetch_add(1, Ordering::Relaxed);
                1e9
            }
        };
        Ok(j + 1e4 * outside)
    }
}

/// Proposes the plan that minimises the objective from `problem.start`, moving only
/// `settings.free` within their ranges.
pub fn balance(problem: &Problem, settings: &Settings) -> Result<Proposal> {
    let free = settings.free;
    if free.is_empty() {
        return Err(Error::InvalidParameter {
            name: "free".into(),
            message: format!("name at least one lever to move ({})", Lever::names()),
        });
    }
    settings
        .weights
        .check()
        .map_err(|(field, message)| Error::InvalidParameter {
            name: format!("objective.{field}"),
            message,
        })?;
    let model = problem
        .start
        .build(problem.text, problem.name, problem.base)?;
    let catalogue = model.catalogue.clone();
    let start = evaluate_built(problem, &settings.weights, problem.start, model)?;
    let x0: Vec<f64> = free
        .iter()
        .map(|f| f.get(problem.start).clamp(f.lo, f.hi))
        .collect();
    let mut simplex = vec![x0.clone()];
    for (i, f) in free.iter().enumerate() {
        let step = 0.2 * (f.hi - f.lo);
        let mut x = x0.clone();
        x[i] = if x0[i] + step <= f.hi {
            x0[i] + step
        } else {
            x0[i] - step
        };
        simplex.push(x);
    }
    let (evaluations, failed) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let cost = Cost {
        problem,
        catalogue: &catalogue,
        settings,
        evaluations: &evaluations,
        failed: &failed,
    };
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(1e-3)
        .map_err(|e| argmin_error(&e))?;
    // each iteration evaluates 1–2 points (a shrink n + 1): bound the iterations so that the
    // evaluations stay within the budget
    let iterations = (settings.max_evaluations / 2).max(1) as u64;
    let result = Executor::new(cost, solver)
        .configure(|s| s.max_iters(iterations))
        .run()
        .map_err(|e| argmin_error(&e))?;
    let best = result.state().get_best_param().cloned().unwrap_or(x0);
    // what a surgeon can set: 0.1° / 0.1 mm / 0.1 %, within the ranges
    let rounded: Vec<f64> = best
        .iter()
        .zip(free)
        .map(|(x, f)| ((x * 10.0).round() / 10.0).clamp(f.lo, f.hi))
        .collect();
    let (c, _) = clamped(problem.start, free, &catalogue, &rounded);
    let proposed = evaluate_configuration(problem, &settings.weights, &c)?;
    Ok(Proposal {
        start,
        proposed,
        evaluations: evaluations.load(Ordering::Relaxed) + 2,
        failed: failed.load(Ordering::Relaxed),
    })
}

fn argmin_error(e: &argmin::core::Error) -> Error {
    Error::InvalidParameter {
        name: "auto-balance".into(),
        message: format!("the optimiser stopped: {e}"),
    }
}

/// The lever values of a configuration, for messages: `varus 0.21°, slope -0.4°`.
pub fn describe_free(free: &[Free], c: &Configuration) -> String {
    free.iter()
        .map(|f| match &f.knob {
            Knob::Lever(l) => {
                let sp = if l.unit == "mm" { " " } else { "" };
                format!("{} {:.2}{sp}{}", l.name, l.get(&c.levers), l.unit)
            }
            Knob::Release(b) => format!("release {b} {:.2} %", f.get(c)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Free lists parse with and without ranges; mistakes say what was expected.
    #[test]
    fn free_lists_parse_and_refuse_mistakes() {
        let f = Free::parse_list("varus, slope=-2:2.5,release:aMCL=-5:5").unwrap();
        assert_eq!(f.len(), 3);
        assert_eq!((f[0].lo, f[0].hi), (-6.0, 6.0));
        assert_eq!((f[1].lo, f[1].hi), (-2.0, 2.5));
        assert_eq!(f[2].name(), "release:aMCL");
        for (s, want) in [
            ("varsu", "expected a lever (varus, slope"),
            ("varus=-8:2", "within −6 … +6 °"),
            ("varus=2:1", "lo < hi"),
            ("varus=a", "expected varus=lo:hi"),
            ("varus,varus", "given twice"),
            ("release:", "expected release:<bundle>"),
            ("", "name at least one lever"),
        ] {
            let e = Free::parse_list(s).unwrap_err().to_string();
            assert!(e.contains(want), "{s}: {e}");
        }
    }
}
