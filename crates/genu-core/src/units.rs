//! The one place where model-file units become SI (physics.md): millimetres → metres,
//! degrees → radians, N/mm → N/m, N·s/mm → N·s/m, MPa → Pa, and N/mm^e → N/m^e (× 1000^e).

use crate::math::{exp_so3, Mat3, Vec3};

/// Metres per millimetre.
pub const MM: f64 = 1e-3;

/// A millimetre vector in metres.
pub fn mm(v: [f64; 3]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2]) * MM
}

/// Degrees to radians.
pub fn deg(x: f64) -> f64 {
    x.to_radians()
}

/// Rotation from successive rotations about the x, y and z axes (degrees, fixed axes):
/// `R = Rz · Ry · Rx`.
pub fn rotation_xyz_deg(r: [f64; 3]) -> Mat3 {
    exp_so3(&(Vec3::z() * deg(r[2])))
        * exp_so3(&(Vec3::y() * deg(r[1])))
        * exp_so3(&(Vec3::x() * deg(r[0])))
}

/// N/mm → N/m.
pub fn n_per_mm(x: f64) -> f64 {
    x * 1e3
}

/// N·s/mm → N·s/m.
pub fn ns_per_mm(x: f64) -> f64 {
    x * 1e3
}

/// A contact stiffness in N/mm^e → N/m^e.
pub fn n_per_mm_pow(k: f64, e: f64) -> f64 {
    k * 1000f64.powf(e)
}

/// MPa → Pa.
pub fn mpa(x: f64) -> f64 {
    x * 1e6
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions() {
        assert!((n_per_mm_pow(72800.0, 2.5) - 72800.0 * 31_622_776.601_683_79).abs() < 1.0);
        assert_eq!(mm([1.0, 2.0, 3.0]), Vec3::new(1e-3, 2e-3, 3e-3));
        let r = rotation_xyz_deg([0.0, 0.0, 90.0]);
        assert!((r * Vec3::x() - Vec3::y()).norm() < 1e-15);
    }
}
