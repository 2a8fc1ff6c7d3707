//! Small math helpers shared by every force element and solver: skew matrices, the SO(3)
//! exponential and logarithm, and the cubic STEP function of physics.md.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// 3-vector in SI units (metres, newtons, …: the name of the variable says which).
pub type Vec3 = Vector3<f64>;
/// 3×3 matrix.
pub type Mat3 = Matrix3<f64>;

/// Skew-symmetric cross-product matrix: `skew(a) * b == a × b`.
#[inline]
pub fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation matrix of the rotation vector `phi` (axis × angle, rad).
#[inline]
pub fn exp_so3(phi: &Vec3) -> Mat3 {
    Rotation3::from_scaled_axis(*phi).into_inner()
}

/// Rotation vector (axis × angle, rad, angle in [0, π]) of a rotation matrix; robust to
/// round-off near 0 and π.
pub fn log_so3(r: &Mat3) -> Vec3 {
    let v = 0.5
        * Vec3::new(
            r[(2, 1)] - r[(1, 2)],
            r[(0, 2)] - r[(2, 0)],
            r[(1, 0)] - r[(0, 1)],
        );
    let s = v.norm();
    let c = 0.5 * (r.trace() - 1.0);
    let theta = s.atan2(c);
    if theta < 1e-6 {
        return v * (1.0 + theta * theta / 6.0);
    }
    if theta < std::f64::consts::PI - 1e-4 {
        return v * (theta / s);
    }
    // near π: axis from the symmetric part, sign from v
    let b = 0.5 * (r + r.transpose()) - c * Mat3::identity();
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .unwrap_or(0);
    let mut axis = b.column(k).into_owned();
    if axis.dot(&v) < 0.0 {
        axis = -axis;
    }
    axis.normalize() * theta
}

/// Inverse of the left Jacobian of SO(3): `δφ = J_l⁻¹(φ) ψ` when `exp(φ)` is perturbed on the
/// left by `exp(ψ)`.
pub fn left_jacobian_inverse(phi: &Vec3) -> Mat3 {
    let theta = phi.norm();
    let k = skew(phi);
    if theta < 1e-6 {
        return Mat3::identity() - 0.5 * k + (1.0 / 12.0) * k * k;
    }
    let half = 0.5 * theta;
    let coef = (1.0 - half * half.cos() / half.sin()) / (theta * theta);
    Mat3::identity() - 0.5 * k + coef * k * k
}

/// Cubic STEP of ADAMS (physics.md): `h0` for `x ≤ x0`, `h1` for `x ≥ x1`,
/// `h0 + (h1 − h0) Δ² (3 − 2Δ)` between, with `Δ = (x − x0)/(x1 − x0)`.
/// Returns the value and its derivative with respect to `x`.
#[inline]
pub fn step(x: f64, x0: f64, h0: f64, x1: f64, h1: f64) -> (f64, f64) {
    if x <= x0 {
        (h0, 0.0)
    } else if x >= x1 {
        (h1, 0.0)
    } else {
        let w = x1 - x0;
        let d = (x - x0) / w;
        (
            h0 + (h1 - h0) * d * d * (3.0 - 2.0 * d),
            (h1 - h0) * 6.0 * d * (1.0 - d) / w,
        )
    }
}

/// Symmetric part of a matrix.
#[inline]
pub fn sym(m: &Mat3) -> Mat3 {
    0.5 * (m + m.transpose())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_is_c1_and_hits_its_ends() {
        assert_eq!(step(-1.0, 0.0, 2.0, 1.0, 5.0), (2.0, 0.0));
        assert_eq!(step(3.0, 0.0, 2.0, 1.0, 5.0), (5.0, 0.0));
        let (mid, slope) = step(0.5, 0.0, 2.0, 1.0, 5.0);
        assert!((mid - 3.5).abs() < 1e-15);
        assert!((slope - 4.5).abs() < 1e-12);
        let (a, _) = step(1e-9, 0.0, 0.0, 1.0, 1.0);
        assert!(a < 1e-17);
    }

    #[test]
    fn exp_log_round_trip_and_jacobian() {
        #[allow(clippy::approx_constant, reason = "just short of π on purpose")]
        for phi in [
            Vec3::new(1e-9, 0.0, 0.0),
            Vec3::new(0.0, 3.14159, 0.0),
            Vec3::new(1.0, 2.0, -0.5).normalize() * 3.1,
        ] {
            assert!((log_so3(&exp_so3(&phi)) - phi).norm() < 1e-9, "{phi}");
        }
        let phi = Vec3::new(0.3, -0.7, 1.1);
        let r = exp_so3(&phi);
        assert!((log_so3(&r) - phi).norm() < 1e-12);
        let psi = Vec3::new(1e-6, -2e-6, 0.5e-6);
        let moved = log_so3(&(exp_so3(&psi) * r));
        let predicted = phi + left_jacobian_inverse(&phi) * psi;
        assert!((moved - predicted).norm() < 1e-11);
    }
}
