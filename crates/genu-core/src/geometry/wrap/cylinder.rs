//! A cylinder obstacle ([`WrapCylinder`]): radius R about the frame's z axis, infinite, one-sided:
//! the cable passes on the side given by its `sense` σ — it turns about +z (σ = +1) or −z
//! (σ = −1) from P to Q. In the cross-section (2D, p = (P_x, P_y), ρ = |p| > R) the tangent
//! from P touches the circle at angle α = ∠p + σ acos(R/ρ_p), the one from Q at
//! β = ∠q − σ acos(R/ρ_q); the cable wraps while the arc between them, Δφ = σ(β − α) taken in
//! (−π, π], is positive (the straight line would cross the obstacle's σ side; at Δφ = 0 it
//! touches and the two paths agree, with their gradients). Unrolled onto the plane the path
//! — the tangent from P, the helix, the tangent to Q, all of one pitch — is a straight line:
//!
//! ```text
//!     L = √(H² + V²),   H = s_p + R Δφ + s_q,   s = √(ρ² − R²),   V = Q_z − P_z,
//!     ∂H/∂p = −e_p,   e_p = σ R J p / ρ² − s p / ρ²      (the unit tangent from P, J p = (−p_y, p_x)),
//!     ∂e_p/∂p = σ R (J/ρ² − 2 J p pᵀ/ρ⁴) − p pᵀ/(s ρ²) − s I/ρ² + 2 s p pᵀ/ρ⁴,
//!     ∇L = (H ∇H + V ∇V)/L,   ∇²L = (∇H ∇Hᵀ + H ∇²H + ∇V ∇Vᵀ − ∇L ∇Lᵀ)/L
//! ```
//!
//! (Q's terms the same with −σ; H is a sum of a function of p and one of q, so ∇²H has no
//! cross block). Not wrapping, the path is the segment: ∇L = (−u, u), ∇²L = ±(I − u uᵀ)/L.
//! Wraps of more than half a turn are not represented (Δφ is taken in (−π, π]).

use super::WrapPath;
use crate::math::{Mat3, Vec3};

/// A cylinder about its frame's z axis through the origin (m), wrapped on one side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrapCylinder {
    /// Radius (m).
    pub radius: f64,
    /// +1: the cable turns about +z from P to Q; −1: about −z.
    pub sense: f64,
}

/// The unit tangent e from a point p (2D, ρ > R) to the circle of radius `r` turning with
/// `sense`, the tangent length s, and ∂e/∂p (see the module doc).
fn tangent(p: (f64, f64), r: f64, sense: f64) -> ((f64, f64), f64, [[f64; 2]; 2]) {
    let (x, y) = p;
    let rho2 = x * x + y * y;
    let s = (rho2 - r * r).sqrt();
    let (jx, jy) = (-y, x);
    let e = (
        (sense * r * jx - s * x) / rho2,
        (sense * r * jy - s * y) / rho2,
    );
    let pp = [[x * x, x * y], [y * x, y * y]];
    let jpp = [[jx * x, jx * y], [jy * x, jy * y]];
    let jm = [[0.0, -1.0], [1.0, 0.0]];
    let rho4 = rho2 * rho2;
    let mut de = [[0.0; 2]; 2];
    for i in 0..2 {
        for k in 0..2 {
            let id = if i == k { 1.0 } else { 0.0 };
            de[i][k] = sense * r * (jm[i][k] / rho2 - 2.0 * jpp[i][k] / rho4)
                - pp[i][k] / (s * rho2)
                - s * id / rho2
                + 2.0 * s * pp[i][k] / rho4;
        }
    }
    (e, s, de)
}

/// `a` taken in (−π, π].
fn wrap_angle(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let mut w = a % t;
    if w <= -std::f64::consts::PI {
        w += t;
    } else if w > std::f64::consts::PI {
        w -= t;
    }
    w
}

impl WrapCylinder {
    /// The cable's path from `p` to `q` (obstacle frame, m; both outside the cylinder: inside
    /// it the tangent lengths are NaN, which the solvers report as non-finite).
    pub fn path(&self, p: &Vec3, q: &Vec3) -> WrapPath {
        let (r, sigma) = (self.radius, self.sense);
        let (p2, q2) = ((p.x, p.y), (q.x, q.y));
        let rho_p = p.x.hypot(p.y);
        let rho_q = q.x.hypot(q.y);
        let alpha = p.y.atan2(p.x) + sigma * (r / rho_p).acos();
        let beta = q.y.atan2(q.x) - sigma * (r / rho_q).acos();
        let arc = wrap_angle(sigma * (beta - alpha));
        // (NaN, an end inside the cylinder, goes on: the path's numbers are NaN)
        if arc <= 0.0 {
            return WrapPath::straight(p, q);
        }
        let (ep, sp, dep) = tangent(p2, r, sigma);
        let (eq, sq, deq) = tangent(q2, r, -sigma);
        let h = sp + r * arc + sq;
        let v = q.z - p.z;
        let l = h.hypot(v);
        // ∇H and ∇V over (P, Q)
        let gh = [Vec3::new(-ep.0, -ep.1, 0.0), Vec3::new(-eq.0, -eq.1, 0.0)];
        let gv = [Vec3::new(0.0, 0.0, -1.0), Vec3::new(0.0, 0.0, 1.0)];
        let grad = [(h * gh[0] + v * gv[0]) / l, (h * gh[1] + v * gv[1]) / l];
        let hh = |d: &[[f64; 2]; 2]| {
            Mat3::new(
                -d[0][0], -d[0][1], 0.0, -d[1][0], -d[1][1], 0.0, 0.0, 0.0, 0.0,
            )
        };
        let hess_h = [hh(&dep), hh(&deq)];
        let mut hessian = [[Mat3::zeros(); 2]; 2];
        for a in 0..2 {
            for b in 0..2 {
                let mut m = gh[a] * gh[b].transpose() + gv[a] * gv[b].transpose()
                    - grad[a] * grad[b].transpose();
                if a == b {
                    m += h * hess_h[a];
                }
                hessian[a][b] = m / l;
            }
        }
        let t1 = Vec3::new(p.x + sp * ep.0, p.y + sp * ep.1, p.z + v * sp / h);
        let t2 = Vec3::new(q.x + sq * eq.0, q.y + sq * eq.1, q.z - v * sq / h);
        WrapPath {
            length: l,
            grad,
            hessian,
            contact: [t1, t2],
            arc,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points around a 20 mm cylinder, on both sides and at several heights, each with a
    /// sense (alternating).
    fn cases() -> Vec<(Vec3, Vec3, f64)> {
        super::super::checks::cases(40)
            .into_iter()
            .enumerate()
            .map(|(k, (p, q))| (p, q, if k % 2 == 0 { -1.0 } else { 1.0 }))
            .collect()
    }

    /// The tangent points lie on the cylinder, the cable is tangent there, and the length is
    /// the segments' plus the helix's.
    #[test]
    fn the_path_is_tangent_segments_and_a_helix() {
        let c = WrapCylinder {
            radius: 0.02,
            sense: -1.0,
        };
        let mut wrapped = 0;
        for (p, q, sense) in cases() {
            let c = WrapCylinder { sense, ..c };
            let w = c.path(&p, &q);
            if !w.wraps() {
                continue;
            }
            wrapped += 1;
            let [t1, t2] = w.contact;
            for t in [t1, t2] {
                assert!((t.x.hypot(t.y) - 0.02).abs() < 1e-12);
            }
            // tangent: the segment is perpendicular to the radius at its tangent point
            let n1 = Vec3::new(t1.x, t1.y, 0.0);
            assert!((t1 - p).dot(&n1).abs() < 1e-12 * (t1 - p).norm());
            let helix = (0.02 * w.arc).hypot(t2.z - t1.z);
            let total = (t1 - p).norm() + helix + (q - t2).norm();
            assert!((total - w.length).abs() < 1e-12, "{total} vs {}", w.length);
            // −∂L/∂P is the direction towards the first tangent point
            assert!((w.grad[0] + (t1 - p).normalize()).norm() < 1e-12);
            assert!((w.grad[1] - (q - t2).normalize()).norm() < 1e-12);
        }
        assert!(wrapped >= 10, "{wrapped} of 40 cases wrap");
    }

    /// The length is the shortest path over the cylinder: no path through two other tangent
    /// points (a 4-parameter search around them) is shorter, and the planar belt
    /// (V = 0) is s_p + R Δφ + s_q.
    #[test]
    fn the_path_is_the_shortest() {
        let r = 0.02;
        let on = |th: f64, z: f64| Vec3::new(r * th.cos(), r * th.sin(), z);
        let mut tried = 0;
        for (p, q, sense) in cases() {
            let c = WrapCylinder { radius: r, sense };
            let w = c.path(&p, &q);
            if !w.wraps() {
                continue;
            }
            let th = |t: &Vec3| t.y.atan2(t.x);
            let (a0, b0) = (th(&w.contact[0]), th(&w.contact[1]));
            let (z1, z2) = (w.contact[0].z, w.contact[1].z);
            let len = |a: f64, za: f64, b: f64, zb: f64| {
                let (t1, t2) = (on(a, za), on(b, zb));
                let arc = wrap_angle(sense * (b - a));
                (t1 - p).norm() + (r * arc).hypot(zb - za) + (q - t2).norm()
            };
            assert!((len(a0, z1, b0, z2) - w.length).abs() < 1e-12);
            for k in 0..400 {
                let d = 1e-3 * ((k % 7) as f64 - 3.0);
                let e = 1e-4 * ((k % 5) as f64 - 2.0);
                let f = 1e-3 * ((k % 3) as f64 - 1.0);
                let g = 1e-4 * ((k % 11) as f64 - 5.0);
                let (a, b) = (a0 + d, b0 + f);
                // a path, if its segments stay outside: P and Q on the outer side of the
                // tangent planes at their points
                let seen = |x: &Vec3, t: &Vec3| (x - t).dot(&Vec3::new(t.x, t.y, 0.0)) >= 0.0;
                if !(seen(&p, &on(a, 0.0)) && seen(&q, &on(b, 0.0))) {
                    continue;
                }
                tried += 1;
                assert!(len(a, z1 + e, b, z2 + g) >= w.length - 1e-15);
            }
        }
        assert!(tried > 1000, "{tried} feasible paths tried");
        let c = WrapCylinder {
            radius: r,
            sense: -1.0,
        };
        let (p, q) = (Vec3::new(0.0, 0.05, 0.0), Vec3::new(0.0, -0.05, 0.0));
        let s = (0.05f64.powi(2) - r * r).sqrt();
        let expect = 2.0 * s + r * (std::f64::consts::PI - 2.0 * (r / 0.05).acos());
        let w = c.path(&p, &q);
        assert!(
            (w.length - expect).abs() < 1e-15,
            "{} vs {expect}",
            w.length
        );
        // the sense picks the side: the path passes through x > 0 for σ = −1 from +y to −y
        assert!(w.contact[0].x > 0.0 && w.contact[1].x > 0.0);
    }

    /// The gradient and Hessian are the length's derivatives at every case, wrapped or not
    /// ([`super::super::checks::derivatives_match`]).
    #[test]
    fn gradient_and_hessian_match_central_differences() {
        for (p, q, sense) in cases() {
            let c = WrapCylinder {
                radius: 0.02,
                sense,
            };
            super::super::checks::derivatives_match(&|p, q| c.path(p, q), &p, &q);
        }
    }

    /// At lift-off (Δφ → 0) the wrapped and the straight path meet with their gradients.
    #[test]
    fn lift_off_is_continuous() {
        let c = WrapCylinder {
            radius: 0.02,
            sense: -1.0,
        };
        super::super::checks::lift_off_is_continuous(&|p, q| c.path(p, q), 0.04);
    }

    /// An end inside the cylinder gives a NaN length, never a straight path through it.
    #[test]
    fn an_end_inside_is_not_a_number() {
        let c = WrapCylinder {
            radius: 0.02,
            sense: 1.0,
        };
        let w = c.path(&Vec3::new(0.01, 0.0, 0.0), &Vec3::new(0.0, 0.05, 0.0));
        assert!(w.length.is_nan());
    }
}
