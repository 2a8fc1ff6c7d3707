//! Wrapping obstacles: the shortest path of a massless, frictionless cable (a tendon) from a
//! point P to a point Q over a smooth obstacle fixed to a body, with its length's gradient and
//! Hessian in P and Q (the obstacle's frame).
//!
//! - [`WrapCylinder`]: one-sided, infinite; the path in closed form (tangent lines and a
//!   helix, [`cylinder`]).
//! - [`WrapEllipsoid`]: closed; the path's arc a geodesic found by shooting, its derivatives
//!   from the shooting's own variations ([`ellipsoid`]).
//!
//! For either, by the envelope theorem ∂L/∂P = −u_P, the unit direction from P along the
//! cable, and ∂L/∂Q = u_Q, the direction at Q: a tension T pulls P and Q along the cable, and
//! the obstacle takes the rest (the cable's forces and moments sum to zero).

pub mod cylinder;
pub mod ellipsoid;

pub use cylinder::WrapCylinder;
pub use ellipsoid::{WrapEllipsoid, WrapHint};

use crate::math::{Mat3, Vec3};

/// An obstacle a cable wraps over (its own frame, m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WrapObstacle {
    /// A cylinder about the frame's z axis, wrapped on one side.
    Cylinder(WrapCylinder),
    /// An ellipsoid with its semi-axes along the frame's axes.
    Ellipsoid(WrapEllipsoid),
}

impl WrapObstacle {
    /// The cable's path from `p` to `q` (obstacle frame, m): see each shape's `path`.
    pub fn path(&self, p: &Vec3, q: &Vec3) -> WrapPath {
        match self {
            WrapObstacle::Cylinder(c) => c.path(p, q),
            WrapObstacle::Ellipsoid(e) => e.path(p, q),
        }
    }

    /// [`WrapObstacle::path`] warm-started from `hint` (the ellipsoid's shooting; the
    /// cylinder's closed form needs none), which keeps this path's solution.
    pub fn path_from(&self, p: &Vec3, q: &Vec3, hint: &mut WrapHint) -> WrapPath {
        match self {
            WrapObstacle::Cylinder(c) => c.path(p, q),
            WrapObstacle::Ellipsoid(e) => e.path_from(p, q, hint),
        }
    }

    /// Whether `x` (obstacle frame, m) lies inside the obstacle or on its surface.
    pub fn contains(&self, x: &Vec3) -> bool {
        match self {
            WrapObstacle::Cylinder(c) => x.x.hypot(x.y) <= c.radius,
            WrapObstacle::Ellipsoid(e) => e.level(x) <= 1.0,
        }
    }
}

/// A cable path's length and derivatives in its end points (obstacle frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrapPath {
    /// Length (m).
    pub length: f64,
    /// ∂L/∂P, ∂L/∂Q: minus the unit direction at P, the unit direction at Q.
    pub grad: [Vec3; 2],
    /// ∂²L/∂P², ∂²L/∂P∂Q, ∂²L/∂Q∂P, ∂²L/∂Q² (1/m).
    pub hessian: [[Mat3; 2]; 2],
    /// Where the cable leaves P's straight segment and joins Q's (the tangent points on the
    /// obstacle; P and Q themselves when it does not wrap).
    pub contact: [Vec3; 2],
    /// Wrap angle (rad, 0 when not wrapping): the cylinder's Δφ about its axis; over an
    /// ellipsoid the angle between the cable's directions where it meets and leaves it (the
    /// arc's angle on a sphere).
    pub arc: f64,
}

impl WrapPath {
    /// The straight segment from `p` to `q`.
    pub fn straight(p: &Vec3, q: &Vec3) -> WrapPath {
        let d = q - p;
        let l = d.norm();
        let u = d / l;
        let k = (Mat3::identity() - u * u.transpose()) / l;
        WrapPath {
            length: l,
            grad: [-u, u],
            hessian: [[k, -k], [-k, k]],
            contact: [*p, *q],
            arc: 0.0,
        }
    }

    /// No path: every number NaN (an end inside the obstacle; the solvers report it as
    /// non-finite).
    pub fn not_a_number() -> WrapPath {
        let n = f64::NAN;
        WrapPath {
            length: n,
            grad: [Vec3::repeat(n); 2],
            hessian: [[Mat3::repeat(n); 2]; 2],
            contact: [Vec3::repeat(n); 2],
            arc: n,
        }
    }

    /// Whether the cable touches the obstacle.
    pub fn wraps(&self) -> bool {
        self.arc > 0.0
    }
}

/// Checks both shapes' tests share.
#[cfg(test)]
pub(crate) mod checks {
    use super::WrapPath;
    use crate::math::Vec3;

    /// `n` pairs of end points around an obstacle of about 20 mm at the origin, on all sides
    /// and at several heights.
    pub fn cases(n: usize) -> Vec<(Vec3, Vec3)> {
        (0..n)
            .map(|k| {
                let t = k as f64;
                let p = Vec3::new(
                    0.03 * (0.7 * t).cos() - 0.01,
                    0.05 + 0.02 * (1.3 * t).sin(),
                    0.02 * (0.9 * t).sin(),
                );
                let q = Vec3::new(
                    0.04 + 0.01 * (0.4 * t).cos(),
                    -0.03 + 0.035 * (1.7 * t).cos(),
                    0.015 * (2.1 * t).cos(),
                );
                (p, q)
            })
            .collect()
    }

    /// At `p`, `q`: the gradient and Hessian are the length's derivatives (central
    /// differences, steps of 1e-7 m; a direction whose step changes whether the cable wraps
    /// is skipped) within 1e-7 and 1e-5 of the Hessian's largest entry, and the Hessian is
    /// symmetric (∂²L/∂P∂Q = (∂²L/∂Q∂P)ᵀ) within 1e-6 of it.
    pub fn derivatives_match(path: &dyn Fn(&Vec3, &Vec3) -> WrapPath, p: &Vec3, q: &Vec3) {
        let h = 1e-7;
        let w = path(p, q);
        let scale = w
            .hessian
            .iter()
            .flatten()
            .map(|m| m.abs().max())
            .fold(1.0, f64::max);
        let asym = (w.hessian[0][1] - w.hessian[1][0].transpose()).abs().max();
        assert!(asym < 1e-6 * scale, "∂²L/∂P∂Q ≠ (∂²L/∂Q∂P)ᵀ by {asym}");
        for end in 0..2 {
            for k in 0..3 {
                let mut d = Vec3::zeros();
                d[k] = h;
                let (pp, qp, pm, qm) = if end == 0 {
                    (p + d, *q, p - d, *q)
                } else {
                    (*p, q + d, *p, q - d)
                };
                let (wp, wm) = (path(&pp, &qp), path(&pm, &qm));
                if wp.wraps() != w.wraps() || wm.wraps() != w.wraps() {
                    continue;
                }
                let num = (wp.length - wm.length) / (2.0 * h);
                assert!((num - w.grad[end][k]).abs() < 1e-7, "grad {end} {k}");
                for other in 0..2 {
                    let num = (wp.grad[other] - wm.grad[other]) / (2.0 * h);
                    let col = w.hessian[other][end].column(k);
                    assert!(
                        (num - col).abs().max() < 1e-5 * scale,
                        "hessian {other}{end} column {k}: {num} vs {col}"
                    );
                }
            }
        }
    }

    /// From P = (30, 100, 0) mm, Q swept over 2 000 steps of a circle of `radius` about z
    /// (at z = 10 mm, from −0.2 rad to −1.4 rad) across lift-off: a path at every step, the
    /// length and its gradient continuous, and the cable starts to wrap once.
    pub fn lift_off_is_continuous(path: &dyn Fn(&Vec3, &Vec3) -> WrapPath, radius: f64) {
        let p = Vec3::new(0.03, 0.1, 0.0);
        let mut last: Option<WrapPath> = None;
        let mut changes = 0;
        for k in 0..2000 {
            let a = -0.2 - 1.2 * k as f64 / 2000.0;
            let q = Vec3::new(radius * a.cos(), radius * a.sin(), 0.01);
            let w = path(&p, &q);
            assert!(w.length.is_finite(), "no path at {a}");
            if let Some(l) = last {
                if l.wraps() != w.wraps() {
                    changes += 1;
                }
                assert!((w.length - l.length).abs() < 1e-4, "length jumps at {a}");
                assert!(
                    (w.grad[1] - l.grad[1]).norm() < 5e-3,
                    "gradient jumps at {a}"
                );
            }
            last = Some(w);
        }
        assert_eq!(changes, 1, "the path should start to wrap once");
    }
}
