//! Coulomb friction with stiction (ADAMS-style), opposing the tangential slip velocity v_t:
//!
//! ```text
//!     F_t = −μ(|v_t|) F_n v_t / |v_t|
//!     μ(v) = STEP(v, 0, 0, v_s, μ_s)            v ≤ v_s
//!          = STEP(v, v_s, μ_s, v_d, μ_d)        v > v_s
//! ```
//!
//! with v_s = 1 mm/s and v_d = 10 mm/s by default. μ(v)/v → 0 as v → 0, so the force is
//! smooth through zero slip; [`Friction::force`] returns it with its exact Jacobian with
//! respect to the slip velocity.

use crate::math::{step, Mat3, Vec3};

/// Friction coefficients and transition velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction {
    /// Static coefficient μ_s.
    pub mu_static: f64,
    /// Dynamic coefficient μ_d.
    pub mu_dynamic: f64,
    /// Stiction transition velocity v_s (m/s).
    pub v_static: f64,
    /// Dynamic transition velocity v_d (m/s).
    pub v_dynamic: f64,
}

impl Friction {
    /// Coefficient μ(v) and dμ/dv at slip speed v ≥ 0 (m/s).
    pub fn mu(&self, v: f64) -> (f64, f64) {
        if v <= self.v_static {
            step(v, 0.0, 0.0, self.v_static, self.mu_static)
        } else {
            step(
                v,
                self.v_static,
                self.mu_static,
                self.v_dynamic,
                self.mu_dynamic,
            )
        }
    }

    /// The same friction without its stiction peak (μ_s = μ_d): monotone in the slip speed.
    pub fn without_stiction(&self) -> Friction {
        Friction {
            mu_static: self.mu_dynamic,
            ..*self
        }
    }

    /// Friction force for normal force `f_n` (N ≥ 0) and tangential slip `v_t` (m/s), and
    /// `∂F_t/∂v_t` (N·s/m).
    pub fn force(&self, f_n: f64, v_t: &Vec3) -> (Vec3, Mat3) {
        let s = v_t.norm();
        if s < 1e-15 || f_n <= 0.0 {
            return (Vec3::zeros(), Mat3::zeros());
        }
        let t = v_t / s;
        let (mu, dmu) = self.mu(s);
        let f = -mu * f_n * t;
        let tt = t * t.transpose();
        let jac = -f_n * (mu / s * (Mat3::identity() - tt) + dmu * tt);
        (f, jac)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stiction_curve_and_jacobian() {
        let fr = Friction {
            mu_static: 0.03,
            mu_dynamic: 0.01,
            v_static: 1e-3,
            v_dynamic: 1e-2,
        };
        assert_eq!(fr.mu(0.0).0, 0.0);
        assert!((fr.mu(1e-3).0 - 0.03).abs() < 1e-15);
        assert!((fr.mu(0.5).0 - 0.01).abs() < 1e-15);
        let (f, _) = fr.force(100.0, &Vec3::new(0.2, 0.0, 0.0));
        assert!((f - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-12);
        let v = Vec3::new(3e-3, -1e-3, 2e-3);
        let (_, jac) = fr.force(50.0, &v);
        let h = 1e-9;
        for k in 0..3 {
            let mut dv = Vec3::zeros();
            dv[k] = h;
            let num = (fr.force(50.0, &(v + dv)).0 - fr.force(50.0, &(v - dv)).0) / (2.0 * h);
            assert!((num - jac.column(k)).norm() < 1e-5 * jac.norm());
        }
    }
}
