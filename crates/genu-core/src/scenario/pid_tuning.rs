//! Tuning a squat's controller (thesis §2.4; physics.md) by closed-loop runs of the model
//! itself, its gains set through [`crate::model::overrides`]:
//!
//! - [`Rule::Tendon`], the thesis's rule for models with tendons: the smallest K_p (with
//!   K_d = K_p · 10⁻³ s and K_i = 5 N/(mm·s)) at which the squat's largest setpoint error
//!   stays below a share of the hip's travel (1 %).
//! - [`Rule::ZieglerNichols`], continuous cycling: the hip held at its assembly height
//!   (the setpoint's descent moved past the run) for `hold_s`, K_i = K_d = 0, the smallest
//!   K_p at which the error's oscillation no longer decays (amplitude ratio ≥ 1) is the
//!   ultimate gain K_U, its period P_U; then the "no overshoot" gains. A loop damped at every
//!   gain (a second-order plant, as the squat's leg is) has no K_U: the tuning says so and
//!   names the largest ratio it saw.

use crate::control::pid::PidGains;
use crate::control::tuning::{
    oscillation, search, tendon_rule, ziegler_nichols_no_overshoot, GainSearch, Oscillation,
};
use crate::error::{Error, Result};
use crate::model::overrides::{apply, Override};
use crate::model::Model;
use crate::scenario::squat::{self, SquatOptions};
use std::path::Path;

/// Which rule tunes the gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// The smallest K_p whose squat tracks within `percent_of_travel`, K_d = K_p · 10⁻³ s,
    /// K_i = 5 N/(mm·s).
    Tendon {
        /// The bound on the largest error (% of the hip's travel).
        percent_of_travel: f64,
    },
    /// Continuous cycling with the hip held for `hold_s`.
    ZieglerNichols {
        /// How long each closed-loop run holds the hip (s).
        hold_s: f64,
    },
}

/// One closed-loop run of a tuning.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    /// The gains it ran with.
    pub gains: PidGains,
    /// Tendon: the largest setpoint error (% of the travel). Ziegler–Nichols: the error's
    /// amplitude ratio (0 without an oscillation).
    pub measure: f64,
    /// Ziegler–Nichols: the oscillation measured, if any.
    pub oscillation: Option<Oscillation>,
    /// Whether the rule's property held.
    pub holds: bool,
}

/// A tuning's result.
#[derive(Debug)]
pub struct Tuning {
    /// The controller tuned.
    pub controller: String,
    /// The gains it had.
    pub before: PidGains,
    /// The gains found.
    pub gains: PidGains,
    /// Ziegler–Nichols: K_U (N/mm) and P_U (s).
    pub ultimate: Option<(f64, f64)>,
    /// Every run, in order.
    pub trials: Vec<Trial>,
}

/// The overrides that set `controller`'s gains.
pub fn gain_overrides(controller: &str, g: &PidGains) -> Vec<Override> {
    [
        ("kp_n_per_mm", g.kp_n_per_mm),
        ("ki_n_per_mm_s", g.ki_n_per_mm_s),
        ("kd_n_s_per_mm", g.kd_n_s_per_mm),
    ]
    .into_iter()
    .map(|(f, value)| Override {
        path: format!("controller.{controller}.{f}"),
        value,
    })
    .collect()
}

/// Tunes the squat model `text` (named `name`, meshes from `base`) by `rule`, searching K_p
/// by `gains` (its start, when None, the model's K_p); `progress(trials so far, K_p)` is told
/// before each run.
pub fn tune(
    text: &str,
    name: &str,
    base: &Path,
    rule: Rule,
    gains: Option<GainSearch>,
    progress: &dyn Fn(usize, f64),
) -> Result<Tuning> {
    let model = Model::from_str(text, name, base)?;
    let opts = SquatOptions::from_model(&model)?;
    let controller = opts.settings.controller.clone();
    let c = model
        .controller(&controller)
        .ok_or_else(|| Error::InvalidParameter {
            name: "controller".into(),
            message: format!("model '{}' has no controller '{controller}'", model.name),
        })?;
    // the model's gains (the law's are on metres)
    let before = PidGains {
        kp_n_per_mm: c.pid.kp * 1e-3,
        ki_n_per_mm_s: c.pid.ki * 1e-3,
        kd_n_s_per_mm: c.pid.kd * 1e-3,
    };
    let kp0 = before.kp_n_per_mm.max(1.0);
    let gs = gains.unwrap_or(GainSearch {
        start: kp0,
        factor: 1.5,
        min: kp0 / 100.0,
        max: kp0 * 100.0,
        rel_tol: 0.05,
    });
    let runs = std::cell::Cell::new(0usize);
    let (found, bound) = match rule {
        Rule::Tendon { percent_of_travel } => {
            if !(percent_of_travel.is_finite() && percent_of_travel > 0.0) {
                return Err(Error::InvalidParameter {
                    name: "percent_of_travel".into(),
                    message: format!(
                        "expected a positive share of the travel, got {percent_of_travel} %"
                    ),
                });
            }
            let found = search(
                &gs,
                |kp| {
                    progress(runs.get(), kp);
                    runs.set(runs.get() + 1);
                    let g = tendon_rule(kp);
                    let m = with_gains(text, name, base, &controller, &g, &[])?;
                    let sq = squat::run(&m, &SquatOptions::from_model(&m)?)?;
                    Ok((sq.tracking().percent_of_travel(), None, g))
                },
                |(pct, _, _): &(f64, Option<Oscillation>, PidGains)| *pct < percent_of_travel,
            )?;
            (found, percent_of_travel)
        }
        Rule::ZieglerNichols { hold_s } => {
            if !(hold_s.is_finite() && hold_s > 0.0 && hold_s <= 60.0) {
                return Err(Error::InvalidParameter {
                    name: "hold_s".into(),
                    message: format!("expected a hold of 0 to 60 s, got {hold_s} s"),
                });
            }
            // the descent moved past the run: the hip held at its assembly height
            let hold = [
                Override {
                    path: format!("controller.{controller}.setpoint.start_s"),
                    value: hold_s + 1.0,
                },
                Override {
                    path: format!("controller.{controller}.setpoint.end_s"),
                    value: hold_s + 2.0,
                },
                Override {
                    path: "scenario.end_s".into(),
                    value: hold_s,
                },
            ];
            let found = search(
                &gs,
                |kp| {
                    progress(runs.get(), kp);
                    runs.set(runs.get() + 1);
                    let g = PidGains {
                        kp_n_per_mm: kp,
                        ki_n_per_mm_s: 0.0,
                        kd_n_s_per_mm: 0.0,
                    };
                    let m = with_gains(text, name, base, &controller, &g, &hold)?;
                    let sq = squat::run(&m, &SquatOptions::from_model(&m)?)?;
                    let r = &sq.record;
                    let (t, e) = (
                        r.values("time_s").unwrap_or_default(),
                        r.values("pid_error_mm").unwrap_or_default(),
                    );
                    let o = oscillation(&t, &e);
                    Ok((o.map_or(0.0, |o| o.amplitude_ratio), o, g))
                },
                |(ratio, _, _)| *ratio >= 1.0,
            )?;
            (found, 1.0)
        }
    };
    let trials: Vec<Trial> = found
        .tries
        .iter()
        .map(|(_, (m, o, g))| Trial {
            gains: *g,
            measure: *m,
            oscillation: *o,
            holds: match rule {
                Rule::Tendon { .. } => *m < bound,
                Rule::ZieglerNichols { .. } => *m >= bound,
            },
        })
        .collect();
    let failure = |what: String| -> Error {
        let reason = found
            .failed
            .as_ref()
            .map(|(k, e)| format!("; the run at K_p = {k:.4} N/mm failed: {e}"))
            .unwrap_or_default();
        Error::InvalidParameter {
            name: format!("tuning of controller '{controller}'"),
            message: format!("{what}{reason}"),
        }
    };
    let Some(a) = found.above else {
        let tried = trials
            .iter()
            .map(|t| format!("{:.4} N/mm: {:.4}", t.gains.kp_n_per_mm, t.measure))
            .collect::<Vec<_>>()
            .join(", ");
        return Err(match rule {
            Rule::Tendon { percent_of_travel } => failure(format!(
                "no K_p up to {:.4} N/mm keeps the error below {percent_of_travel} % of the travel (K_p: error %: {tried})",
                gs.max
            )),
            Rule::ZieglerNichols { .. } => failure(format!(
                "no sustained oscillation up to K_p = {:.4} N/mm: the loop is damped at every gain tried (K_p: amplitude ratio: {tried}); continuous cycling needs an ultimate gain — use the tendon rule",
                trials.last().map_or(gs.max, |t| t.gains.kp_n_per_mm)
            )),
        });
    };
    let (gains, ultimate) = match rule {
        Rule::Tendon { .. } => (trials[a].gains, None),
        Rule::ZieglerNichols { .. } => {
            let ku = trials[a].gains.kp_n_per_mm;
            let pu = trials[a]
                .oscillation
                .map(|o| o.period_s)
                .ok_or_else(|| failure(format!("no period measured at K_U = {ku} N/mm")))?;
            (ziegler_nichols_no_overshoot(ku, pu), Some((ku, pu)))
        }
    };
    Ok(Tuning {
        controller,
        before,
        gains,
        ultimate,
        trials,
    })
}

/// The model of `text` with `controller`'s gains `g` and the `extra` overrides.
fn with_gains(
    text: &str,
    name: &str,
    base: &Path,
    controller: &str,
    g: &PidGains,
    extra: &[Override],
) -> Result<Model> {
    let mut o = gain_overrides(controller, g);
    o.extend_from_slice(extra);
    Model::from_str(&apply(text, name, &o)?, name, base)
}

impl Tuning {
    /// The model file `text` with the gains found set in place, under a first line saying how
    /// (`how`, e.g. the command).
    pub fn tuned_text(&self, text: &str, name: &str, how: &str) -> Result<String> {
        let t = apply(text, name, &gain_overrides(&self.controller, &self.gains))?;
        let g = &self.gains;
        Ok(format!(
            "# controller '{}' tuned by {how}: K_p {:.4} N/mm, K_i {:.4} N/(mm·s), K_d {:.4} N·s/mm (were {}, {}, {})\n{t}",
            self.controller,
            g.kp_n_per_mm,
            g.ki_n_per_mm_s,
            g.kd_n_s_per_mm,
            self.before.kp_n_per_mm,
            self.before.ki_n_per_mm_s,
            self.before.kd_n_s_per_mm
        ))
    }
}
