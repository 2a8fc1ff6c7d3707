//! Knee kinematics in the Grood & Suntay (1983) joint coordinate system.
//!
//! e₁ = the femoral medio-lateral axis (the femur frame's z), e₃ = the tibial long axis (the
//! tibia frame's y), e₂ = e₃ × e₁ normalised (the floating axis, anterior when aligned).
//!
//! * flexion: angle of e₂ from the femoral x axis about −z (positive as the foot moves
//!   posteriorly): `atan2(−e₂·y_F, e₂·x_F)`.
//! * varus (adduction) positive: `asin(−m·e₃)` with m the medial unit vector (+z for a left
//!   knee, −z for a right one) — the distal tibia moving medially.
//! * internal rotation positive: the tibia's anterior axis turning towards medial, the angle
//!   from e₂ to x_T about e₃, signed by the side.
//! * translations of the tibial origin relative to the femoral origin: along e₂ (anterior),
//!   along m (medial) and along e₃ (proximal).

use crate::math::Vec3;
use crate::mech::Pose;

/// Joint angles (deg) and translations (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jcs {
    /// Flexion (deg).
    pub flexion_deg: f64,
    /// Varus (+) / valgus (−) (deg).
    pub varus_deg: f64,
    /// Internal (+) / external (−) tibial rotation (deg).
    pub internal_rotation_deg: f64,
    /// Anterior tibial translation (mm).
    pub anterior_mm: f64,
    /// Medial tibial translation (mm).
    pub medial_mm: f64,
    /// Proximal tibial translation (mm).
    pub proximal_mm: f64,
}

/// Grood–Suntay angles of the tibia frame relative to the femur frame (both world poses);
/// `left` chooses which side is medial.
pub fn grood_suntay(femur: &Pose, tibia: &Pose, left: bool) -> Jcs {
    let (xf, yf, zf) = (
        femur.r.column(0).into_owned(),
        femur.r.column(1).into_owned(),
        femur.r.column(2).into_owned(),
    );
    let xt: Vec3 = tibia.r.column(0).into_owned();
    let e1 = zf;
    let e3: Vec3 = tibia.r.column(1).into_owned();
    let e2 = e3.cross(&e1).normalize();
    let side = if left { 1.0 } else { -1.0 };
    let m = side * zf;
    let flexion = (-e2.dot(&yf)).atan2(e2.dot(&xf));
    let varus = (-m.dot(&e3)).clamp(-1.0, 1.0).asin();
    let psi = e2.cross(&xt).dot(&e3).atan2(e2.dot(&xt));
    let d = tibia.p - femur.p;
    Jcs {
        flexion_deg: flexion.to_degrees(),
        varus_deg: varus.to_degrees(),
        internal_rotation_deg: -side * psi.to_degrees(),
        anterior_mm: d.dot(&e2) * 1e3,
        medial_mm: d.dot(&m) * 1e3,
        proximal_mm: d.dot(&e3) * 1e3,
    }
}

/// The inverse of [`grood_suntay`]: the tibia frame's world pose from the joint coordinates
/// and the femur frame (e.g. to pose the tibia for display from a result table's row).
pub fn tibia_from_grood_suntay(femur: &Pose, j: &Jcs, left: bool) -> Pose {
    let (xf, yf, zf) = (
        femur.r.column(0).into_owned(),
        femur.r.column(1).into_owned(),
        femur.r.column(2).into_owned(),
    );
    let side = if left { 1.0 } else { -1.0 };
    let (a, b) = (j.flexion_deg.to_radians(), j.varus_deg.to_radians());
    let psi = -side * j.internal_rotation_deg.to_radians();
    let e1: Vec3 = zf;
    let e2: Vec3 = a.cos() * xf - a.sin() * yf;
    let e3: Vec3 = b.cos() * e1.cross(&e2) - side * b.sin() * e1;
    let xt: Vec3 = psi.cos() * e2 + psi.sin() * e3.cross(&e2);
    let zt = xt.cross(&e3);
    let r = crate::math::Mat3::from_columns(&[xt, e3, zt]);
    // d·e2 = anterior, d·m = medial, d·e3 = proximal
    let m = side * zf;
    let basis = crate::math::Mat3::from_rows(&[e2.transpose(), m.transpose(), e3.transpose()]);
    let rhs = Vec3::new(j.anterior_mm, j.medial_mm, j.proximal_mm) * 1e-3;
    let d = basis.lu().solve(&rhs).unwrap_or_else(Vec3::zeros);
    Pose { r, p: femur.p + d }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::exp_so3;

    #[test]
    fn pure_rotations_read_back() {
        let f = Pose::identity();
        let t = Pose {
            r: exp_so3(&Vec3::new(0.0, 0.0, -0.5)),
            p: Vec3::new(0.001, -0.03, 0.002),
        };
        let j = grood_suntay(&f, &t, true);
        assert!((j.flexion_deg - 0.5f64.to_degrees()).abs() < 1e-12);
        assert!(j.varus_deg.abs() < 1e-12 && j.internal_rotation_deg.abs() < 1e-12);
        // left knee: tibia turned about its long axis so its anterior axis points medially (+z)
        let t = Pose {
            r: exp_so3(&Vec3::new(0.0, -0.1, 0.0)),
            p: Vec3::zeros(),
        };
        assert!(
            (grood_suntay(&f, &t, true).internal_rotation_deg - 0.1f64.to_degrees()).abs() < 1e-12
        );
        assert!(
            (grood_suntay(&f, &t, false).internal_rotation_deg + 0.1f64.to_degrees()).abs() < 1e-12
        );
        // left knee varus: the tibial axis tilts so the distal end moves medially (+z)
        let t = Pose {
            r: exp_so3(&Vec3::new(-0.05, 0.0, 0.0)),
            p: Vec3::zeros(),
        };
        assert!((grood_suntay(&f, &t, true).varus_deg - 0.05f64.to_degrees()).abs() < 1e-9);
    }

    #[test]
    fn the_inverse_reads_back_any_pose() {
        let f = Pose {
            r: exp_so3(&Vec3::new(0.1, -0.2, 0.05)),
            p: Vec3::new(0.01, 0.02, -0.03),
        };
        for (k, left) in [(0, true), (1, false), (2, true)] {
            let t = Pose {
                r: exp_so3(&Vec3::new(
                    0.07 * k as f64 - 0.05,
                    0.1,
                    -0.9 - 0.3 * k as f64,
                )),
                p: Vec3::new(0.002, -0.031, 0.004 * k as f64),
            };
            let t = Pose {
                r: f.r * t.r,
                p: f.p + f.r * t.p,
            };
            let back = tibia_from_grood_suntay(&f, &grood_suntay(&f, &t, left), left);
            assert!(
                (back.r - t.r).norm() < 1e-12 && (back.p - t.p).norm() < 1e-15,
                "{k}: {back:?} vs {t:?}"
            );
        }
    }
}
