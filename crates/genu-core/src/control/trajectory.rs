//! Setpoint trajectories.
//!
//! **Quintic** from `from` to `to` over [t₀, t₁] (zero velocity and acceleration at both ends;
//! physics.md: the squat's setpoint and the passive flexion's drive): with s = (t − t₀)/(t₁ − t₀)
//! clamped to [0, 1] and T = t₁ − t₀,
//!
//! ```text
//!     q(t)  = from + (to − from) (10 s³ − 15 s⁴ + 6 s⁵)
//!     q̇(t)  = (to − from) 30 s² (1 − s)² / T
//!     q̈(t)  = (to − from) 60 s (1 − s) (1 − 2 s) / T²
//! ```
//!
//! The velocity peaks at mid-time at 15/8 of the mean rate (to − from)/T.

/// A quintic move between two values (see the module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quintic {
    /// Value before and at the start.
    pub from: f64,
    /// Value at and after the end.
    pub to: f64,
    /// Start time (s).
    pub t0: f64,
    /// End time (s), after `t0`.
    pub t1: f64,
}

impl Quintic {
    /// Value, rate (per s) and acceleration (per s²) at time `t` (s); constant outside
    /// [t₀, t₁].
    pub fn at(&self, t: f64) -> (f64, f64, f64) {
        let span = self.t1 - self.t0;
        let s = ((t - self.t0) / span).clamp(0.0, 1.0);
        let d = self.to - self.from;
        let inside = t > self.t0 && t < self.t1;
        let value = self.from + d * (s * s * s * (10.0 - 15.0 * s + 6.0 * s * s));
        let (rate, accel) = if inside {
            (
                d * (30.0 * s * s * (1.0 - s) * (1.0 - s) / span),
                d * (60.0 * s * (1.0 - s) * (1.0 - 2.0 * s) / (span * span)),
            )
        } else {
            (0.0, 0.0)
        };
        (value, rate, accel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ends at rest, the value at mid-time halfway, the peak rate 15/8 of the mean, and rate
    /// and acceleration the derivatives of the value (central differences).
    #[test]
    fn the_quintic_starts_and_ends_at_rest_and_its_rates_are_its_derivatives() {
        let q = Quintic {
            from: 0.95,
            to: 0.55,
            t0: 1.0,
            t1: 3.0,
        };
        for t in [0.0, 1.0, 3.0, 5.0] {
            let (_, v, a) = q.at(t);
            assert_eq!((v, a), (0.0, 0.0), "t = {t}");
        }
        assert_eq!(q.at(0.5).0, 0.95);
        assert_eq!(q.at(4.0).0, 0.55);
        assert!((q.at(2.0).0 - 0.75).abs() < 1e-15);
        let mean = (0.55 - 0.95) / 2.0;
        assert!((q.at(2.0).1 - 15.0 / 8.0 * mean).abs() < 1e-12);
        let h = 1e-5;
        for t in [1.1, 1.5, 2.0, 2.7, 2.99] {
            let (_, v, a) = q.at(t);
            let dv = (q.at(t + h).0 - q.at(t - h).0) / (2.0 * h);
            let da = (q.at(t + h).1 - q.at(t - h).1) / (2.0 * h);
            assert!((v - dv).abs() < 1e-8, "t = {t}: rate {v} vs {dv}");
            assert!((a - da).abs() < 1e-6, "t = {t}: acceleration {a} vs {da}");
        }
    }
}
