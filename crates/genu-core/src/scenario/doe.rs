//! Design of experiments for contact parameters (thesis §2.3.3; physics.md): the squat run at
//! every combination of a few factors' levels (full factorial), each run scored by the power
//! of its tibiofemoral contact force over 5–50 Hz (Welch's PSD), the run with the least power
//! the choice — the band holds the contact's unwanted high-frequency oscillation, not the
//! squat's motion. The signal is scored from the descent's start (the controller's setpoint
//! start, unless a time is given): before it the leg settles from its assembly pose, a
//! transient of the start, not of the squat.
//!
//! A factor is one or more model-file paths set together ([`crate::model::overrides`]; e.g.
//! both compartments' damping), with its levels. The first factor varies slowest. Each run is
//! independent of the others and of the thread that ran it, so the table is the same bit for
//! bit for any number of threads.

use crate::analysis::welch::{welch, Detrend, WelchOptions};
use crate::error::{Error, Result};
use crate::model::overrides::{apply, Override};
use crate::model::Model;
use crate::scenario::squat::{self, SquatOptions};
use std::path::Path;
use std::str::FromStr;

/// Most runs a design may have (checked before any is started).
pub const MAX_RUNS: usize = 10_000;

/// One factor: the model-file paths it sets, all to the same level, and its levels.
#[derive(Debug, Clone, PartialEq)]
pub struct Factor {
    /// Paths (`contact.pf.max_damping_ns_per_mm`, …), set together.
    pub paths: Vec<String>,
    /// Its levels, in the order of the runs.
    pub levels: Vec<f64>,
}

impl FromStr for Factor {
    type Err = Error;

    /// `PATH[+PATH…]=L1,L2,…`, e.g.
    /// `contact.tf_medial.max_damping_ns_per_mm+contact.tf_lateral.max_damping_ns_per_mm=100,375`.
    fn from_str(s: &str) -> Result<Factor> {
        let bad = |message: String| Error::InvalidParameter {
            name: format!("factor '{s}'"),
            message,
        };
        let (paths, levels) = s.split_once('=').ok_or_else(|| {
            bad(
                "expected PATH[+PATH…]=L1,L2,…, e.g. contact.pf.max_damping_ns_per_mm=20,60,180"
                    .into(),
            )
        })?;
        let levels: Vec<f64> = levels
            .split(',')
            .map(|l| {
                l.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        bad(format!(
                            "expected a comma list of finite numbers, got '{}'",
                            l.trim()
                        ))
                    })
            })
            .collect::<Result<_>>()?;
        let paths: Vec<String> = paths.split('+').map(|p| p.trim().to_string()).collect();
        for p in &paths {
            // the path's own check, with the first level
            format!("{p}={}", levels[0])
                .parse::<Override>()
                .map_err(|e| bad(e.to_string()))?;
        }
        Ok(Factor { paths, levels })
    }
}

/// The levels of every run of the full factorial design of `factors`, the first factor
/// slowest; refuses an empty design, a factor without levels and more than [`MAX_RUNS`] runs.
pub fn full_factorial(factors: &[Factor]) -> Result<Vec<Vec<f64>>> {
    if factors.is_empty() {
        return Err(Error::InvalidParameter {
            name: "factors".into(),
            message: "expected at least one factor".into(),
        });
    }
    let mut total: usize = 1;
    for f in factors {
        if f.levels.is_empty() {
            return Err(Error::InvalidParameter {
                name: format!("factor {}", f.paths.join("+")),
                message: "expected at least one level".into(),
            });
        }
        total = total.saturating_mul(f.levels.len());
    }
    if total > MAX_RUNS {
        return Err(Error::InvalidParameter {
            name: "factors".into(),
            message: format!("the design has {total} runs; at most {MAX_RUNS}"),
        });
    }
    let mut runs = vec![Vec::with_capacity(factors.len())];
    for f in factors {
        runs = runs
            .into_iter()
            .flat_map(|r| {
                f.levels.iter().map(move |&l| {
                    let mut r = r.clone();
                    r.push(l);
                    r
                })
            })
            .collect();
    }
    Ok(runs)
}

/// A design: the squat model, its factors and the scoring.
#[derive(Debug, Clone)]
pub struct Design<'a> {
    /// The model file's text (a squat, `[scenario] kind = "squat"`).
    pub text: &'a str,
    /// Its name in messages.
    pub name: &'a str,
    /// The folder its mesh paths are relative to.
    pub base: &'a Path,
    /// The factors.
    pub factors: &'a [Factor],
    /// The column scored (`tf_force_N`).
    pub signal: String,
    /// The band summed (Hz), inclusive.
    pub band_hz: (f64, f64),
    /// Welch's settings for the signal (sampled at the squat's rows).
    pub welch: WelchOptions,
    /// The time the scoring starts at (s); `None`: the controller's setpoint start.
    pub from_s: Option<f64>,
    /// Worker threads (at least one is used).
    pub threads: usize,
}

impl Design<'_> {
    /// The thesis's scoring: `tf_force_N` over 5–50 Hz, Welch with 64-sample segments (0.32 s
    /// at the squat's 5 ms rows: 3.125 Hz bins) half overlapping, each segment's line
    /// removed.
    pub fn scoring() -> (String, (f64, f64), WelchOptions) {
        (
            "tf_force_N".into(),
            (5.0, 50.0),
            WelchOptions {
                segment_len: 64,
                overlap: 32,
                detrend: Detrend::Linear,
            },
        )
    }
}

/// One run's measures.
#[derive(Debug, Clone, PartialEq)]
pub struct Measures {
    /// The signal's power in the band (its unit squared: N²).
    pub band_power: f64,
    /// The time the scoring started at (s).
    pub from_s: f64,
    /// Flexion at the run's end (deg).
    pub flexion_end_deg: f64,
    /// Simulated time at the run's end (s).
    pub end_s: f64,
    /// The signal's last value (its unit: N).
    pub signal_end: f64,
    /// The largest setpoint error (mm).
    pub max_error_mm: f64,
}

/// One run: its levels and its measures, or why it failed.
#[derive(Debug)]
pub struct Run {
    /// The factors' levels, in the factors' order.
    pub levels: Vec<f64>,
    /// Its measures.
    pub result: Result<Measures>,
}

/// Runs every combination (see the module doc), `finished(done, total)` told after each;
/// refuses a design whose paths are not in the model, whose model is not a squat or whose
/// signal is not one of its columns, before running any. A run that fails holds its error.
pub fn run(design: &Design, finished: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<Run>> {
    let combos = full_factorial(design.factors)?;
    // every path set once on the model's text, and the model a squat, before any run
    let first = apply(
        design.text,
        design.name,
        &overrides(design.factors, &combos[0]),
    )?;
    let m = Model::from_str(&first, design.name, design.base)?;
    let columns = squat::columns(&m)?;
    if !columns.contains(&design.signal) {
        return Err(no_signal(&design.signal, &columns));
    }
    let total = combos.len();
    let results = crate::parallel::map_indexed(
        total,
        design.threads,
        |i| one(design, &combos[i]),
        |done| finished(done, total),
    );
    Ok(combos
        .into_iter()
        .zip(results)
        .map(|(levels, result)| Run { levels, result })
        .collect())
}

/// The overrides of one run.
fn overrides(factors: &[Factor], levels: &[f64]) -> Vec<Override> {
    factors
        .iter()
        .zip(levels)
        .flat_map(|(f, &value)| {
            f.paths.iter().map(move |p| Override {
                path: p.clone(),
                value,
            })
        })
        .collect()
}

/// The error of a signal the squat does not record.
fn no_signal(signal: &str, columns: &[String]) -> Error {
    Error::InvalidParameter {
        name: "signal".into(),
        message: format!(
            "the squat has no column '{signal}' (its columns: {})",
            columns.join(", ")
        ),
    }
}

/// One run's squat and its measures.
fn one(design: &Design, levels: &[f64]) -> Result<Measures> {
    let text = apply(design.text, design.name, &overrides(design.factors, levels))?;
    let model = Model::from_str(&text, design.name, design.base)?;
    let opts = SquatOptions::from_model(&model)?;
    let sq = squat::run(&model, &opts)?;
    let rec = &sq.record;
    let x = rec
        .values(&design.signal)
        .ok_or_else(|| no_signal(&design.signal, &rec.columns))?;
    let from_s = match design.from_s {
        Some(t) => t,
        None => model
            .controller(&opts.settings.controller)
            .map_or(0.0, |c| c.setpoint.t0),
    };
    let first = rec
        .values("time_s")
        .unwrap_or_default()
        .iter()
        .position(|&t| t >= from_s - 1e-9)
        .unwrap_or(x.len());
    let spectrum = welch(
        &x[first..],
        1.0 / opts.settings.record_every_s,
        design.welch,
    )
    .map_err(|e| Error::InvalidParameter {
        name: "scoring".into(),
        message: format!("{} from {from_s} s of the squat: {e}", design.signal),
    })?;
    let last = |c: &str| {
        rec.values(c)
            .and_then(|v| v.last().copied())
            .unwrap_or(f64::NAN)
    };
    Ok(Measures {
        band_power: spectrum.band_power(design.band_hz.0, design.band_hz.1),
        from_s,
        flexion_end_deg: last("flexion_deg"),
        end_s: last("time_s"),
        signal_end: *x.last().unwrap_or(&f64::NAN),
        max_error_mm: sq.tracking().max_error_mm,
    })
}

/// The run with the least band power among those that reached the squat's stop flexion
/// (within 0.5°), if any did.
pub fn best(runs: &[Run], stop_flexion_deg: f64) -> Option<usize> {
    runs.iter()
        .enumerate()
        .filter_map(|(i, r)| r.result.as_ref().ok().map(|m| (i, m)))
        .filter(|(_, m)| m.flexion_end_deg >= stop_flexion_deg - 0.5)
        .min_by(|a, b| a.1.band_power.total_cmp(&b.1.band_power))
        .map(|(i, _)| i)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_factorial_lists_every_combination_first_factor_slowest() {
        let f = |s: &str| s.parse::<Factor>().unwrap();
        let runs = full_factorial(&[f("a.x=1,2"), f("b.y+c.z=10,20,30")]).unwrap();
        assert_eq!(
            runs,
            vec![
                vec![1.0, 10.0],
                vec![1.0, 20.0],
                vec![1.0, 30.0],
                vec![2.0, 10.0],
                vec![2.0, 20.0],
                vec![2.0, 30.0]
            ]
        );
        assert_eq!(f("b.y+c.z=1").paths, vec!["b.y", "c.z"]);
        let many = vec![f("a.x=1,2,3,4,5,6,7,8,9,10"); 5];
        assert!(full_factorial(&many)
            .unwrap_err()
            .to_string()
            .contains("100000 runs; at most 10000"));
        for (s, what) in [
            ("a.x", "expected PATH[+PATH…]=L1,L2"),
            ("a.x=1,,2", "comma list of finite numbers, got ''"),
            ("a.x=1,nan", "got 'nan'"),
            ("x=1", "expected a path"),
        ] {
            let e = s.parse::<Factor>().unwrap_err().to_string();
            assert!(e.contains(what), "{s}: {e}");
        }
        assert!(full_factorial(&[]).is_err());
    }
}
