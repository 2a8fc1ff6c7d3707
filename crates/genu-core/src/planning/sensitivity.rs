//! Which lever or soft-tissue parameter moves the medial–lateral balance most: a one-at-a-time
//! sensitivity (the tornado chart). Each factor is set low and high about the plan — a lever by
//! a third of its range (±2° varus, ±1 mm resection, …), a bundle's zero-load length and
//! stiffness by the uncertainty spreads — and the RMS over the flexion of the medial–lateral
//! contact force difference is read at both; the factors are ranked by their effect, the
//! larger of the two departures from the plan's own value (a lever at the balanced position
//! moves the difference up both ways: the swing between low and high would hide that).
//! Attachments are left out (three coordinates at each end of six bundles: 36 more factors).

use super::bands::Spreads;
use super::criteria::Columns;
use super::plan::Configuration;
use crate::error::Result;
use crate::model::{Model, Variation};
use crate::scenario::passive_flexion::{self, FlexionOptions, Solver};
use std::path::Path;

/// One factor's bar.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Bar {
    /// The factor (`varus ±2°`, `aMCL l0 ±5 %`, …).
    pub factor: String,
    /// RMS medial–lateral difference with the factor low (N).
    pub low_n: f64,
    /// … and high (N).
    pub high_n: f64,
    /// The larger departure of the two from the plan's own value (N).
    pub effect_n: f64,
}

/// The tornado: the plan's own RMS difference and the bars, largest effect first.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Tornado {
    /// The plan's RMS medial–lateral difference (N).
    pub nominal_n: f64,
    /// The factors, largest effect first (ties by name).
    pub bars: Vec<Bar>,
}

/// A change of a bundle's parameter, applied to a built model.
type Tweak = Box<dyn Fn(&mut Model) + Sync>;

/// A factor: its label, its low and high configurations, and its low and high tweaks (for a
/// bundle's parameter).
type Factor = (String, Configuration, Configuration, Option<(Tweak, Tweak)>);

/// The RMS over the flexion of medial − lateral (N), or NaN where the flexion failed.
fn rms_difference(model: &Model, cols: &Columns) -> f64 {
    let opts = FlexionOptions::from_model(model, Solver::QuasiStatic);
    match passive_flexion::run(model, &opts) {
        Ok(rec) => {
            let m = rec.values(&cols.medial).unwrap_or_default();
            let l = rec.values(&cols.lateral).unwrap_or_default();
            (m.iter().zip(&l).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / m.len().max(1) as f64)
                .sqrt()
        }
        Err(_) => f64::NAN,
    }
}

/// The tornado of `configuration` on the model `text`, on `threads` threads (the same numbers
/// for any count). The levers' bars need the model's `[implant]` (and `[implant.femoral]` for
/// the femoral ones): a lever the model cannot move is left out.
pub fn tornado(
    text: &str,
    name: &str,
    base: &Path,
    configuration: &Configuration,
    spreads: &Spreads,
    threads: usize,
) -> Result<Tornado> {
    let nominal = configuration.build(text, name, base)?;
    let cols = Columns::of(&nominal)?;
    let nominal_n = rms_difference(&nominal, &cols);
    // the factors: (label, low configuration-and-tweak, high …)
    let mut factors: Vec<Factor> = Vec::new();
    for l in &Variation::LEVERS {
        let step = l.max / 3.0;
        let x = l.get(&configuration.levers);
        let (mut lo, mut hi) = (configuration.clone(), configuration.clone());
        l.set(&mut lo.levers, (x - step).max(-l.max));
        l.set(&mut hi.levers, (x + step).min(l.max));
        if lo.build(text, name, base).is_err() {
            continue;
        }
        let sp = if l.unit == "mm" { " " } else { "" };
        factors.push((
            format!("{} ±{:.3}{sp}{}", l.name, step, l.unit).replace(".000", ""),
            lo,
            hi,
            None,
        ));
    }
    for b in &cols.bundles {
        for (what, pct) in [("l0", spreads.l0_pct), ("stiffness", spreads.stiffness_pct)] {
            if pct == 0.0 {
                continue;
            }
            let tweak = |sign: f64, b: String, what: &'static str| -> Tweak {
                Box::new(move |m: &mut Model| {
                    if let Some(i) = m.system.force_index(&b) {
                        if let Some(lig) = m.system.forces[i].as_ligament_mut() {
                            let f = 1.0 + sign * pct / 100.0;
                            match what {
                                "l0" => lig.l0 *= f,
                                _ => lig.k *= f,
                            }
                        }
                    }
                })
            };
            factors.push((
                format!("{b} {what} ±{pct} %"),
                configuration.clone(),
                configuration.clone(),
                Some((tweak(-1.0, b.clone(), what), tweak(1.0, b.clone(), what))),
            ));
        }
    }
    let runs = crate::parallel::map_indexed(
        factors.len() * 2,
        threads,
        |k| {
            let (_, lo, hi, tweaks) = &factors[k / 2];
            let high = k % 2 == 1;
            let c = if high { hi } else { lo };
            let Ok(mut m) = c.build(text, name, base) else {
                return f64::NAN;
            };
            if let Some((tl, th)) = tweaks {
                if high {
                    th(&mut m)
                } else {
                    tl(&mut m)
                }
            }
            rms_difference(&m, &cols)
        },
        |_| {},
    );
    let mut bars: Vec<Bar> = factors
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let (low_n, high_n) = (runs[2 * i], runs[2 * i + 1]);
            Bar {
                factor: f.0.clone(),
                low_n,
                high_n,
                effect_n: (low_n - nominal_n).abs().max((high_n - nominal_n).abs()),
            }
        })
        .collect();
    bars.sort_by(|a, b| {
        b.effect_n
            .total_cmp(&a.effect_n)
            .then_with(|| a.factor.cmp(&b.factor))
    });
    Ok(Tornado { nominal_n, bars })
}
