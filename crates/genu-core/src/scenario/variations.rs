//! Implant variations of a model: the designs that list them (one at a time from the
//! baseline, full factorial) and the sweep that runs a passive flexion of each, in parallel.
//!
//! A sweep's results are in the order of its configurations and each is computed from the
//! model text alone (every configuration builds its own model and starts from its own
//! assembly), so they are the same bit for bit for any number of threads.

use super::passive_flexion::{self, Flexion, FlexionOptions, Observer};
use crate::error::{Error, Result};
use crate::model::{Lever, Variation};
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

/// The most configurations a design may list (a full-factorial design is counted before any
/// is made).
pub const MAX_CONFIGURATIONS: usize = 1_000_000;

/// A lever and the values a design gives it.
pub type Axis<'a> = (&'static Lever, &'a [f64]);

/// The baseline, then each value of each lever alone (in the order given), a configuration
/// listed twice kept once.
pub fn one_at_a_time(axes: &[Axis]) -> Result<Vec<Variation>> {
    count_within(
        axes.iter()
            .try_fold(1usize, |n, (_, v)| n.checked_add(v.len()))
            .unwrap_or(usize::MAX),
    )?;
    let mut configs = vec![Variation::default()];
    for (lever, values) in axes {
        configs.extend(values.iter().map(|&x| {
            let mut v = Variation::default();
            lever.set(&mut v, x);
            v
        }));
    }
    let mut seen = Vec::new();
    configs.retain(|c| {
        let key: Vec<u64> = Variation::LEVERS
            .iter()
            .map(|l| l.get(c).to_bits())
            .collect();
        let new = !seen.contains(&key);
        if new {
            seen.push(key);
        }
        new
    });
    Ok(configs)
}

/// Every combination of the given values (a lever not given stays at 0), the first lever
/// outermost, the last innermost.
pub fn full_factorial(axes: &[Axis]) -> Result<Vec<Variation>> {
    let count = axes
        .iter()
        .try_fold(1usize, |n, (_, v)| n.checked_mul(v.len()))
        .unwrap_or(usize::MAX);
    count_within(count)?;
    let mut configs = vec![Variation::default()];
    for (lever, values) in axes {
        configs = configs
            .iter()
            .flat_map(|c| {
                values.iter().map(move |&x| {
                    let mut v = *c;
                    lever.set(&mut v, x);
                    v
                })
            })
            .collect();
    }
    Ok(configs)
}

fn count_within(count: usize) -> Result<()> {
    if count > MAX_CONFIGURATIONS {
        return Err(Error::InvalidParameter {
            name: "configurations".into(),
            message: format!(
                "the design lists {} configurations; at most {MAX_CONFIGURATIONS}",
                if count == usize::MAX {
                    "more than 2^64".to_string()
                } else {
                    count.to_string()
                }
            ),
        });
    }
    Ok(())
}

/// A sweep: a model text and the configurations to run it in, with the settings of each run.
#[derive(Debug, Clone)]
pub struct Sweep<'a> {
    /// The model file's text.
    pub text: &'a str,
    /// Its name in messages.
    pub name: &'a str,
    /// The folder its mesh paths are relative to.
    pub base: &'a Path,
    /// The configurations, in the order of the results.
    pub configurations: &'a [Variation],
    /// The settings of each configuration's run.
    pub first: FlexionOptions,
    /// The stand-in's settings, where the first solver fails ([`passive_flexion::run_with`]).
    pub standin: Option<FlexionOptions>,
    /// Worker threads (at least one is used).
    pub threads: usize,
    /// Bundle releases every configuration carries (a plan's; empty for none).
    pub releases_pct: &'a std::collections::BTreeMap<String, f64>,
}

/// One configuration's result in a sweep.
#[derive(Debug)]
pub struct Outcome {
    /// The configuration.
    pub variation: Variation,
    /// Its flexion, or why its model did not build.
    pub flexion: Result<Flexion>,
}

/// What a sweep tells and asks as it goes: both have no-op defaults, and `()` does nothing.
pub trait SweepObserver: Sync {
    /// `done` of `total` configurations have finished.
    fn finished(&self, _done: usize, _total: usize) {}
    /// Asked before each configuration and each angle: `true` stops the sweep (the
    /// configurations not finished end with [`Error::Cancelled`]).
    fn cancelled(&self) -> bool {
        false
    }
}

impl SweepObserver for () {}

/// A flexion's observer inside a sweep: its angles ask the sweep whether to go on.
struct Angles<'a>(&'a dyn SweepObserver);

impl Observer for Angles<'_> {
    fn cancelled(&self, _driver_deg: f64) -> bool {
        self.0.cancelled()
    }
}

impl Sweep<'_> {
    /// Runs every configuration, `threads` at a time, and returns their outcomes in order.
    pub fn run(&self, observer: &dyn SweepObserver) -> Vec<Outcome> {
        let total = self.configurations.len();
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        let slots: Vec<Mutex<Option<Result<Flexion>>>> =
            (0..total).map(|_| Mutex::new(None)).collect();
        std::thread::scope(|s| {
            for _ in 0..self.threads.clamp(1, total.max(1)) {
                s.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= total {
                        break;
                    }
                    let result = if stop.load(Ordering::Relaxed) || observer.cancelled() {
                        stop.store(true, Ordering::Relaxed);
                        Err(self.cancelled_error(i))
                    } else {
                        self.one(i, observer)
                    };
                    *crate::sync::lock(&slots[i]) = Some(result);
                    observer.finished(done.fetch_add(1, Ordering::Relaxed) + 1, total);
                });
            }
        });
        self.configurations
            .iter()
            .zip(slots)
            .enumerate()
            .map(|(i, (c, slot))| Outcome {
                variation: *c,
                flexion: slot
                    .into_inner()
                    .unwrap_or_else(|e| e.into_inner())
                    .unwrap_or_else(|| Err(self.cancelled_error(i))),
            })
            .collect()
    }

    /// Configuration `i`'s model and flexion.
    fn one(&self, i: usize, observer: &dyn SweepObserver) -> Result<Flexion> {
        let model = crate::planning::Configuration {
            levers: self.configurations[i],
            releases_pct: self.releases_pct.clone(),
        }
        .build(self.text, self.name, self.base)?;
        Ok(passive_flexion::run_with(
            &model,
            &self.first,
            self.standin.as_ref(),
            &Angles(observer),
        ))
    }

    fn cancelled_error(&self, i: usize) -> Error {
        let c = &self.configurations[i];
        Error::Cancelled {
            scenario: format!("sweep of {}", self.name),
            at: format!("configuration {}", c.describe()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lever(name: &str) -> &'static Lever {
        Lever::named(name).unwrap()
    }

    #[test]
    fn one_at_a_time_starts_at_the_baseline_and_lists_each_configuration_once() {
        let c = one_at_a_time(&[
            (lever("varus"), &[-2.0, 0.0, 2.0]),
            (lever("slope"), &[2.0]),
            (lever("femoral-rotation"), &[3.0]),
        ])
        .unwrap();
        let v = |varus_deg, slope_deg, femoral_rotation_deg| Variation {
            varus_deg,
            slope_deg,
            femoral_rotation_deg,
            ..Default::default()
        };
        assert_eq!(
            c,
            vec![
                v(0.0, 0.0, 0.0),
                v(-2.0, 0.0, 0.0),
                v(2.0, 0.0, 0.0),
                v(0.0, 2.0, 0.0),
                v(0.0, 0.0, 3.0)
            ]
        );
    }

    #[test]
    fn full_factorial_lists_every_combination_first_outermost() {
        let c = full_factorial(&[
            (lever("varus"), &[-1.0, 1.0]),
            (lever("thickness"), &[0.0, 1.0, 2.0]),
        ])
        .unwrap();
        assert_eq!(c.len(), 6);
        assert_eq!((c[0].varus_deg, c[0].thickness_mm), (-1.0, 0.0));
        assert_eq!((c[2].varus_deg, c[2].thickness_mm), (-1.0, 2.0));
        assert_eq!((c[3].varus_deg, c[3].thickness_mm), (1.0, 0.0));
        assert!(c.iter().all(|x| x.slope_deg == 0.0));
    }

    #[test]
    fn a_design_too_large_is_refused_before_it_is_made() {
        let many = vec![0.0; 10_001];
        let e = full_factorial(&[
            (lever("varus"), &many),
            (lever("slope"), &many),
            (lever("thickness"), &many),
        ])
        .unwrap_err();
        assert!(
            e.to_string()
                .contains("1000300030001 configurations; at most 1000000"),
            "{e}"
        );
    }
}
