//! Controller tuning (thesis §2.4; physics.md).
//!
//! **Ziegler–Nichols, "no overshoot"**: with K_i = K_d = 0, raise K_p to the ultimate gain K_U
//! at which the response oscillates steadily, with period P_U; then
//!
//! ```text
//!     K_p = 0.2 K_U,   K_i = 0.2 K_U · 2 / P_U,   K_d = 0.2 K_U · P_U / 3
//! ```
//!
//! **Models with tendons**: raise K_p until the position error stays below 1 % of the total
//! imposed travel; then K_d = K_p · 10⁻³ (s) and K_i = 5 N/(mm·s).
//!
//! Telling a steady oscillation from a decaying or a growing one is [`oscillation`]: the
//! response's successive maxima give the period, and their swings to the minima after them
//! the ratio of successive amplitudes (1: steady; below 1: decaying; above 1: growing).
//!
//! Both rules look for the smallest gain at which a closed-loop run shows something (a steady
//! oscillation; an error below the bound): [`search`] brackets it geometrically and bisects
//! the bracket, assuming the property holds above the gain and not below it.

use super::pid::PidGains;
use crate::error::{Error, Result};

/// A geometric search for the smallest gain with a property (see [`search`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainSearch {
    /// The first gain tried (N/mm).
    pub start: f64,
    /// The factor between the bracketing tries (> 1).
    pub factor: f64,
    /// The least and the largest gain tried (N/mm).
    pub min: f64,
    /// See `min`.
    pub max: f64,
    /// The bracket's relative width at which the bisection stops (> 0).
    pub rel_tol: f64,
}

impl GainSearch {
    /// That the search is well posed: finite, 0 < min ≤ start ≤ max, factor > 1, 0 < rel_tol < 1.
    pub fn validate(&self) -> Result<()> {
        let ok = [self.start, self.factor, self.min, self.max, self.rel_tol]
            .iter()
            .all(|v| v.is_finite())
            && self.min > 0.0
            && self.min <= self.start
            && self.start <= self.max
            && self.factor > 1.0
            && self.rel_tol > 0.0
            && self.rel_tol < 1.0;
        if ok {
            Ok(())
        } else {
            Err(Error::InvalidParameter {
                name: "gain search".into(),
                message: format!(
                    "expected finite numbers with 0 < min ≤ start ≤ max, factor > 1 and 0 < tolerance < 1, got start {} N/mm, factor {}, min {} N/mm, max {} N/mm, tolerance {}",
                    self.start, self.factor, self.min, self.max, self.rel_tol
                ),
            })
        }
    }
}

/// What a [`search`] found: every try in order, and the bracket's ends as indices into them.
#[derive(Debug)]
pub struct Found<T> {
    /// (gain, its outcome), in the order tried.
    pub tries: Vec<(f64, T)>,
    /// The largest gain tried without the property and the smallest with it, when both were
    /// found (indices into `tries`; `below` is None when the property held at `min`).
    pub below: Option<usize>,
    /// See `below`; None when the property never held up to `max`.
    pub above: Option<usize>,
    /// Where a try failed and the search stopped: its gain and why.
    pub failed: Option<(f64, Error)>,
}

/// The smallest gain in [min, max] at which `holds(eval(gain))`: from `start`, up by `factor`
/// while it does not hold (or down while it does), then bisected geometrically until the
/// bracket's ends are within `rel_tol`. A try that fails stops the search (`failed`).
pub fn search<T>(
    s: &GainSearch,
    mut eval: impl FnMut(f64) -> Result<T>,
    holds: impl Fn(&T) -> bool,
) -> Result<Found<T>> {
    s.validate()?;
    let mut found = Found {
        tries: Vec::new(),
        below: None,
        above: None,
        failed: None,
    };
    let mut try_gain = |k: f64, found: &mut Found<T>| -> Option<bool> {
        match eval(k) {
            Ok(t) => {
                let h = holds(&t);
                found.tries.push((k, t));
                Some(h)
            }
            Err(e) => {
                found.failed = Some((k, e));
                None
            }
        }
    };
    let Some(first) = try_gain(s.start, &mut found) else {
        return Ok(found);
    };
    let mut k = s.start;
    if first {
        found.above = Some(0);
        while k > s.min {
            k = (k / s.factor).max(s.min);
            match try_gain(k, &mut found) {
                None => return Ok(found),
                Some(true) => found.above = Some(found.tries.len() - 1),
                Some(false) => {
                    found.below = Some(found.tries.len() - 1);
                    break;
                }
            }
        }
    } else {
        found.below = Some(0);
        while k < s.max {
            k = (k * s.factor).min(s.max);
            match try_gain(k, &mut found) {
                None => return Ok(found),
                Some(false) => found.below = Some(found.tries.len() - 1),
                Some(true) => {
                    found.above = Some(found.tries.len() - 1);
                    break;
                }
            }
        }
    }
    while let (Some(b), Some(a)) = (found.below, found.above) {
        let (lo, hi) = (found.tries[b].0, found.tries[a].0);
        if hi / lo - 1.0 <= s.rel_tol {
            break;
        }
        let mid = (lo * hi).sqrt();
        match try_gain(mid, &mut found) {
            None => break,
            Some(true) => found.above = Some(found.tries.len() - 1),
            Some(false) => found.below = Some(found.tries.len() - 1),
        }
    }
    Ok(found)
}

/// The "no overshoot" gains from the ultimate gain `ku_n_per_mm` (N/mm) and period `pu_s` (s).
pub fn ziegler_nichols_no_overshoot(ku_n_per_mm: f64, pu_s: f64) -> PidGains {
    let kp = 0.2 * ku_n_per_mm;
    PidGains {
        kp_n_per_mm: kp,
        ki_n_per_mm_s: kp * 2.0 / pu_s,
        kd_n_s_per_mm: kp * pu_s / 3.0,
    }
}

/// The tendon models' rule: K_d = K_p · 10⁻³ s, K_i = 5 N/(mm·s), for the K_p found.
pub fn tendon_rule(kp_n_per_mm: f64) -> PidGains {
    PidGains {
        kp_n_per_mm,
        ki_n_per_mm_s: 5.0,
        kd_n_s_per_mm: kp_n_per_mm * 1e-3,
    }
}

/// An oscillation measured from a response.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Oscillation {
    /// Mean time between successive maxima (s).
    pub period_s: f64,
    /// Geometric mean ratio of successive swings (maximum to the next minimum; 1: steady).
    pub amplitude_ratio: f64,
    /// Swings measured.
    pub peaks: usize,
}

/// The oscillation of samples `x` at times `t` (s): its extrema, each refined by the parabola
/// through it and its neighbours; the period is the mean spacing of the maxima, and each
/// maximum's swing to the minimum after it gives the amplitudes (a swing does not depend on
/// the offset the response oscillates about). None with fewer than three maxima followed by
/// a minimum.
pub fn oscillation(t: &[f64], x: &[f64]) -> Option<Oscillation> {
    let n = t.len().min(x.len());
    // (time, value, is a maximum)
    let mut extrema: Vec<(f64, f64, bool)> = Vec::new();
    for i in 1..n.saturating_sub(1) {
        let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
        let max = b > a && b >= c;
        let min = b < a && b <= c;
        if max || min {
            // vertex of the parabola through the three samples (the spacing taken as the mean
            // of the two beside it)
            let h = 0.5 * (t[i + 1] - t[i - 1]);
            let curv = a - 2.0 * b + c;
            let off = if curv != 0.0 {
                0.5 * (a - c) / curv
            } else {
                0.0
            };
            extrema.push((t[i] + off * h, b - 0.25 * (a - c) * off, max));
        }
    }
    // (time of the maximum, its swing to the next minimum)
    let swings: Vec<(f64, f64)> = extrema
        .windows(2)
        .filter(|w| w[0].2 && !w[1].2)
        .map(|w| (w[0].0, w[0].1 - w[1].1))
        .collect();
    if swings.len() < 3 {
        return None;
    }
    let k = swings.len();
    let period_s = (swings[k - 1].0 - swings[0].0) / (k - 1) as f64;
    let amplitude_ratio = (swings[k - 1].1 / swings[0].1).powf(1.0 / (k - 1) as f64);
    Some(Oscillation {
        period_s,
        amplitude_ratio,
        peaks: k,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn the_rules_give_the_thesis_formulas() {
        let g = ziegler_nichols_no_overshoot(1000.0, 0.3);
        assert!((g.kp_n_per_mm - 200.0).abs() < 1e-12);
        assert!((g.ki_n_per_mm_s - 200.0 * 2.0 / 0.3).abs() < 1e-9);
        assert!((g.kd_n_s_per_mm - 20.0).abs() < 1e-12);
        let t = tendon_rule(300.0);
        assert_eq!((t.kp_n_per_mm, t.ki_n_per_mm_s), (300.0, 5.0));
        assert!((t.kd_n_s_per_mm - 0.3).abs() < 1e-15);
    }

    /// A damped sinusoid e^(−σt) sin(2πt/P) about an offset: period P, and successive maxima in
    /// the ratio e^(−σP); steady and growing ones alike.
    #[test]
    fn the_period_and_the_amplitude_ratio_of_a_damped_sinusoid() {
        let p = 0.25;
        for sigma in [0.8, 0.0, -0.3] {
            let t: Vec<f64> = (0..4000).map(|i| i as f64 * 1e-3).collect();
            let x: Vec<f64> = t
                .iter()
                .map(|&t| 5.0 + (-sigma * t).exp() * (2.0 * PI * t / p).sin())
                .collect();
            let o = oscillation(&t, &x).unwrap();
            assert!(
                (o.period_s - p).abs() < 2e-3 * p,
                "σ {sigma}: period {}",
                o.period_s
            );
            let want = (-sigma * p).exp();
            assert!(
                (o.amplitude_ratio - want).abs() < 0.01 * want,
                "σ {sigma}: ratio {} vs {want}",
                o.amplitude_ratio
            );
            assert_eq!(o.peaks, 16);
        }
        // no oscillation: a ramp
        let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
        assert_eq!(oscillation(&t, &t), None);
    }

    /// The step response of the loop K·G(s) with G(s) = 1/(s + 1)³ under unit feedback, by
    /// RK4 (dt 0.01 s, 60 s).
    fn third_order_step(k: f64) -> (Vec<f64>, Vec<f64>) {
        let f = |x: [f64; 3]| {
            let u = k * (1.0 - x[2]);
            [-x[0] + u, -x[1] + x[0], -x[2] + x[1]]
        };
        let dt = 0.01;
        let mut x = [0.0; 3];
        let (mut t, mut y) = (Vec::new(), Vec::new());
        for i in 0..6000 {
            t.push(i as f64 * dt);
            y.push(x[2]);
            let add = |a: [f64; 3], b: [f64; 3], h: f64| {
                [a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2]]
            };
            let k1 = f(x);
            let k2 = f(add(x, k1, dt / 2.0));
            let k3 = f(add(x, k2, dt / 2.0));
            let k4 = f(add(x, k3, dt));
            for j in 0..3 {
                x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
        (t, y)
    }

    /// Continuous cycling on 1/(s + 1)³: the characteristic polynomial (s + 1)³ + K has its
    /// roots on the imaginary axis at K_U = 8, s = ±i√3, so P_U = 2π/√3 = 3.628 s (Routh);
    /// the search finds both within its 1 % bracket.
    #[test]
    fn the_search_finds_the_ultimate_gain_of_a_third_order_loop() {
        let s = GainSearch {
            start: 1.0,
            factor: 2.0,
            min: 0.1,
            max: 100.0,
            rel_tol: 0.01,
        };
        let found = search(
            &s,
            |k| {
                let (t, y) = third_order_step(k);
                Ok(oscillation(&t, &y))
            },
            |o| o.is_some_and(|o| o.amplitude_ratio >= 1.0),
        )
        .unwrap();
        let (b, a) = (found.below.unwrap(), found.above.unwrap());
        let (lo, hi) = (found.tries[b].0, found.tries[a].0);
        assert!(
            lo < 8.0 && 8.0 <= hi * 1.0005 && hi / lo - 1.0 <= 0.01,
            "{lo} … {hi}"
        );
        let pu = found.tries[a].1.unwrap().period_s;
        let want = 2.0 * PI / 3f64.sqrt();
        assert!((pu - want).abs() < 0.01 * want, "P_U {pu} vs {want}");
        assert!(found.failed.is_none());
    }

    /// Downward from a start that holds; a failed try stops the search where it failed; a
    /// badly posed search is refused.
    #[test]
    fn the_search_goes_down_from_a_start_that_holds_and_stops_at_a_failure() {
        let s = GainSearch {
            start: 1000.0,
            factor: 1.5,
            min: 1.0,
            max: 1e5,
            rel_tol: 0.05,
        };
        // an error of 1200/K %: below 1 % from K = 1200 on
        let f = search(&s, |k| Ok(1200.0 / k), |e| *e < 1.0).unwrap();
        let hi = f.tries[f.above.unwrap()].0;
        assert!((1200.0..=1200.0 * 1.05).contains(&hi), "{hi}");
        let from_above = GainSearch { start: 5000.0, ..s };
        let f = search(&from_above, |k| Ok(1200.0 / k), |e| *e < 1.0).unwrap();
        let (lo, hi) = (f.tries[f.below.unwrap()].0, f.tries[f.above.unwrap()].0);
        assert!(
            lo < 1200.0 && hi >= 1200.0 && hi / lo - 1.0 <= 0.05,
            "{lo} … {hi}"
        );
        assert!(f.tries[1].0 < 5000.0, "the second try is below the start");
        let f = search(&s, |k| Ok(1200.0 / k), |e| *e < 1e-9).unwrap();
        assert!(f.above.is_none() && f.tries.last().unwrap().0 == 1e5);
        let f = search(
            &s,
            |k| {
                if k > 3000.0 {
                    Err(Error::InvalidParameter {
                        name: "run".into(),
                        message: "clamped".into(),
                    })
                } else {
                    Ok(1e6 / k)
                }
            },
            |e| *e < 1.0,
        )
        .unwrap();
        assert!(f.above.is_none() && f.failed.as_ref().unwrap().0 > 3000.0);
        let bad = GainSearch { factor: 1.0, ..s };
        assert!(search(&bad, Ok, |_| true)
            .unwrap_err()
            .to_string()
            .contains("factor > 1"));
    }
}
