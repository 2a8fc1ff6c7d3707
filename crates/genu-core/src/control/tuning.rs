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

use super::pid::PidGains;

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
}
