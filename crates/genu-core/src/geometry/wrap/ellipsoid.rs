//! An ellipsoid obstacle ([`WrapEllipsoid`]): semi-axes (a, b, c) along its frame's axes,
//! F(x) = xᵀA x − 1 with A = diag(1/a², 1/b², 1/c²), closed, so wrapped on whichever side the
//! straight segment P Q would cross it (the segment itself where it misses).
//!
//! The path is the tangent from P to a point T₁, a geodesic of the surface from T₁ to T₂ and
//! the tangent from T₂ to Q, found by shooting (as Scholz et al. 2016, Multibody Syst Dyn
//! 36:195, with the variations of the shooting map itself in place of their Jacobi fields):
//!
//! ```text
//!     geodesic, unit speed:  x′ = t,   t′ = −(tᵀA t / xᵀA²x) A x      (the normal curvature
//!                            along the normal A x/|A x|), from (x₀, t₀) for a length l,
//!     unknowns  w = (x₀, t₀, l),  (X, τ) = the geodesic's end, residuals
//!     R₀ = x₀ᵀA x₀ − 1                        T₁ on the surface,
//!     R₁₋₃ = t₀ − (x₀ − P)/|x₀ − P|           the cable leaves P along the geodesic's start,
//!     R₄ = (x₀ − P)ᵀA x₀                      and touches there (P on T₁'s tangent plane),
//!     R₅ = (X − Q)ᵀA X                        Q on T₂'s tangent plane,
//!     R₆ = (Q − X)·(A X × τ)                  Q along the geodesic's end direction.
//! ```
//!
//! The geodesic is integrated by RK4 in [`STEPS`] equal steps, with the exact derivatives of
//! that discrete map in (x₀, t₀, l) carried along (the variational equations through the same
//! stages), so Newton's matrix ∂R/∂w is exact for the discrete problem. Its start: the sphere's
//! closed form in the scaled space y = (x/a, y/b, z/c), where the ellipsoid is the unit sphere
//! and tangency is kept (the great circle through the tangent points in the plane of P, Q and
//! the centre), mapped back. Lengths: L = |T₁ − P| + l + |Q − T₂|; ∂L/∂P = −u_P and
//! ∂L/∂Q = u_Q (the envelope theorem); the Hessian from the tangent points' motion,
//! dw/d(P, Q) = −(∂R/∂w)⁻¹ ∂R/∂(P, Q):
//!
//! ```text
//!     ∂²L/∂P² = Π_P (I − ∂T₁/∂P),   ∂²L/∂P∂Q = −Π_P ∂T₁/∂Q,   Π_P = (I − u_P u_Pᵀ)/|T₁ − P|,
//!     ∂²L/∂Q∂P = −Π_Q ∂T₂/∂P,       ∂²L/∂Q² = Π_Q (I − ∂T₂/∂Q),  Π_Q = (I − u_Q u_Qᵀ)/|Q − T₂|.
//! ```
//!
//! Accuracy: on a sphere the length is the closed form's within 3e-11 m at a radius of 20 mm
//! (tests). Wraps of more than half a turn about the obstacle are not represented. An end on or
//! inside the ellipsoid, or a shooting that does not converge, gives a NaN length, which the
//! solvers report as non-finite.

use super::WrapPath;
use crate::math::{Mat3, Vec3};
use nalgebra::{SMatrix, SVector};

/// RK4 steps along the geodesic (each of l/STEPS).
pub const STEPS: usize = 32;

/// Planes about the segment tried for the shooting's start.
const SIDES: usize = 16;

/// Newton iterations of the shooting before it gives up.
const MAX_ITERATIONS: usize = 40;

/// Newton iterations from a hint before the cold start takes over.
const WARM_ITERATIONS: usize = 8;

/// The residuals' bound at convergence (each dimensionless, of order one on the obstacle).
const TOLERANCE: f64 = 1e-12;

type V7 = SVector<f64, 7>;
type M7 = SMatrix<f64, 7, 7>;
type M3x7 = SMatrix<f64, 3, 7>;
type M7x3 = SMatrix<f64, 7, 3>;

/// An ellipsoid centred on its frame's origin, its semi-axes along the frame's axes (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrapEllipsoid {
    /// Semi-axes along x, y, z (m, each > 0).
    pub semi_axes: Vec3,
}

/// The geodesic's end and its derivatives in (x₀, t₀, l).
struct End {
    x: Vec3,
    t: Vec3,
    dx: M3x7,
    dt: M3x7,
}

/// The shooting's residuals at w, their Jacobian, and what the result needs.
struct Shot {
    r: V7,
    jac: M7,
    end: End,
    /// Unit direction from P to T₁ and the distance.
    u: Vec3,
    d: f64,
}

/// The geodesic's rate t′ = −s A x (s = tᵀAt / xᵀA²x) at (x, t), and its variation
/// ∂t′/∂x dx + ∂t′/∂t dt for the variations (dx, dt) carried along: with ∂t′/∂x = −s A +
/// (2s/m) A x (A²x)ᵀ and ∂t′/∂t = −(2/m) A x (A t)ᵀ (m = xᵀA²x), diagonal plus rank one, the
/// products are −s A dx + A x ((2s/m)(A²x)ᵀ dx − (2/m)(A t)ᵀ dt), column by column.
#[inline(always)]
fn rates(a: &Vec3, x: &Vec3, t: &Vec3, dx: &M3x7, dt: &M3x7) -> (Vec3, M3x7) {
    let ax = a.component_mul(x);
    let a2x = a.component_mul(&ax);
    let at = a.component_mul(t);
    let m = x.dot(&a2x);
    let s = t.dot(&at) / m;
    let (cx, ct) = (2.0 * s / m, -2.0 / m);
    let sa = s * a;
    let mut dg = M3x7::zeros();
    for j in 0..7 {
        let (vx, vt) = (dx.column(j), dt.column(j));
        let w = cx * a2x.dot(&vx) + ct * at.dot(&vt);
        for i in 0..3 {
            dg[(i, j)] = ax[i] * w - sa[i] * vx[i];
        }
    }
    (-s * ax, dg)
}

/// `m + c n`, with `v` added to its last column (the variations' ∂/∂h).
#[inline(always)]
fn axpy(m: &M3x7, c: f64, n: &M3x7, v: &Vec3) -> M3x7 {
    let mut out = m + n * c;
    for i in 0..3 {
        out[(i, 6)] += v[i];
    }
    out
}

/// The RK4 geodesic from (x₀, t₀) over length `l`, with the discrete map's derivatives in
/// (x₀, t₀, l).
fn flow(a: &Vec3, x0: &Vec3, t0: &Vec3, l: f64) -> End {
    let h = l / STEPS as f64;
    let (mut x, mut t) = (*x0, *t0);
    let mut dx = M3x7::zeros();
    let mut dt = M3x7::zeros();
    for i in 0..3 {
        dx[(i, i)] = 1.0;
        dt[(i, i + 3)] = 1.0;
    }
    // column 6 carries ∂/∂h over the steps (h = l/STEPS); stage i at (x, t) + c h k_{i−1}:
    // k = (x′, t′) = (t, g), its variation (dt, dg)
    for _ in 0..STEPS {
        let (g1, dg1) = rates(a, &x, &t, &dx, &dt);
        let (x2, t2) = (x + 0.5 * h * t, t + 0.5 * h * g1);
        let dx2 = axpy(&dx, 0.5 * h, &dt, &(0.5 * t));
        let dt2 = axpy(&dt, 0.5 * h, &dg1, &(0.5 * g1));
        let (g2, dg2) = rates(a, &x2, &t2, &dx2, &dt2);
        let (x3, t3) = (x + 0.5 * h * t2, t + 0.5 * h * g2);
        let dx3 = axpy(&dx, 0.5 * h, &dt2, &(0.5 * t2));
        let dt3 = axpy(&dt, 0.5 * h, &dg2, &(0.5 * g2));
        let (g3, dg3) = rates(a, &x3, &t3, &dx3, &dt3);
        let (x4, t4) = (x + h * t3, t + h * g3);
        let dx4 = axpy(&dx, h, &dt3, &t3);
        let dt4 = axpy(&dt, h, &dg3, &g3);
        let (g4, dg4) = rates(a, &x4, &t4, &dx4, &dt4);
        let kx = t + 2.0 * t2 + 2.0 * t3 + t4;
        let kt = g1 + 2.0 * g2 + 2.0 * g3 + g4;
        dx = axpy(&dx, h / 6.0, &(dt + (dt2 + dt3) * 2.0 + dt4), &(kx / 6.0));
        dt = axpy(&dt, h / 6.0, &(dg1 + (dg2 + dg3) * 2.0 + dg4), &(kt / 6.0));
        x += kx * (h / 6.0);
        t += kt * (h / 6.0);
    }
    let per = 1.0 / STEPS as f64;
    for m in [&mut dx, &mut dt] {
        let c = m.column(6) * per;
        m.set_column(6, &c);
    }
    End { x, t, dx, dt }
}

/// A direction perpendicular to `v` (unit), chosen from v's smallest component.
fn perpendicular(v: &Vec3) -> Vec3 {
    let k = v.iamin();
    let mut e = Vec3::zeros();
    e[k] = 1.0;
    v.cross(&e).normalize()
}

impl WrapEllipsoid {
    /// diag(A) = (1/a², 1/b², 1/c²).
    fn a(&self) -> Vec3 {
        self.semi_axes.map(|s| 1.0 / (s * s))
    }

    /// xᵀA x: below 1 inside, 1 on the surface.
    pub fn level(&self, x: &Vec3) -> f64 {
        x.component_div(&self.semi_axes).norm_squared()
    }

    /// The residuals and their Jacobian at `w` for ends `p`, `q`.
    fn shoot(&self, a: &Vec3, w: &V7, p: &Vec3, q: &Vec3) -> Shot {
        let x0 = Vec3::new(w[0], w[1], w[2]);
        let t0 = Vec3::new(w[3], w[4], w[5]);
        let ax0 = a.component_mul(&x0);
        let e = x0 - p;
        let d = e.norm();
        let u = e / d;
        let end = flow(a, &x0, &t0, w[6]);
        let ax = a.component_mul(&end.x);
        let b = ax.cross(&end.t);
        let g = q - end.x;
        let mut r = V7::zeros();
        let mut jac = M7::zeros();
        r[0] = x0.dot(&ax0) - 1.0;
        let proj = (Mat3::identity() - u * u.transpose()) / d;
        for i in 0..3 {
            r[1 + i] = t0[i] - u[i];
            jac[(0, i)] = 2.0 * ax0[i];
            jac[(1 + i, 3 + i)] = 1.0;
            for k in 0..3 {
                jac[(1 + i, k)] = -proj[(i, k)];
            }
        }
        r[4] = e.dot(&ax0);
        let r4x = a.component_mul(&(2.0 * x0 - p));
        let r5x = a.component_mul(&(2.0 * end.x - q));
        let r6x = -b + a.component_mul(&end.t.cross(&g));
        let r6t = g.cross(&ax);
        r[5] = (end.x - q).dot(&ax);
        r[6] = g.dot(&b);
        let row5 = r5x.transpose() * end.dx;
        let row6 = r6x.transpose() * end.dx + r6t.transpose() * end.dt;
        for k in 0..7 {
            if k < 3 {
                jac[(4, k)] = r4x[k];
            }
            jac[(5, k)] = row5[k];
            jac[(6, k)] = row6[k];
        }
        Shot { r, jac, end, u, d }
    }

    /// The shooting's start, or `None` where the segment misses the ellipsoid: of the planes
    /// through P and Q — along the surface's normal at the segment's deepest point (the
    /// level's minimum) and [`SIDES`] − 1 more in equal turns about the segment — the one
    /// whose section gives the shortest path ([`WrapEllipsoid::planar`]). On a sphere it is
    /// the path itself.
    fn start(&self, p: &Vec3, q: &Vec3) -> Option<V7> {
        let along = self.deepest(p, q)?;
        let axis = (q - p).normalize();
        let normal = self.a().component_mul(&(p + (q - p) * along));
        let e1 = (normal - axis * normal.dot(&axis))
            .try_normalize(1e-12)
            .unwrap_or_else(|| perpendicular(&axis));
        let e2 = axis.cross(&e1);
        (0..SIDES)
            .map(|k| {
                let th = std::f64::consts::TAU * k as f64 / SIDES as f64;
                self.planar(p, q, &(e1 * th.cos() + e2 * th.sin()))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(w, _)| w)
    }

    /// The path in the plane through P and Q along `side` (⟂ P Q), on that side: in the scaled
    /// space the plane's section of the unit sphere is a circle, the tangents to it from P and
    /// Q and the arc between them a path over it; mapped back, its start (T₁, the direction
    /// there, the arc's length by chords) and its length.
    fn planar(&self, p: &Vec3, q: &Vec3, side: &Vec3) -> (V7, f64) {
        let s = &self.semi_axes;
        let (ph, qh) = (p.component_div(s), q.component_div(s));
        let dx = (qh - ph).normalize();
        let up = side.component_div(s);
        let dy = (up - dx * up.dot(&dx)).normalize();
        let nu = dx.cross(&dy);
        let centre = nu * nu.dot(&ph);
        let rho = (1.0 - centre.norm_squared()).max(0.0).sqrt();
        let flat = |y: &Vec3| ((y - centre).dot(&dx), (y - centre).dot(&dy));
        let (p2, q2) = (flat(&ph), flat(&qh));
        let theta1 = p2.1.atan2(p2.0) - (rho / p2.0.hypot(p2.1)).acos();
        let theta2 = q2.1.atan2(q2.0) + (rho / q2.0.hypot(q2.1)).acos();
        let arc = (theta1 - theta2).rem_euclid(std::f64::consts::TAU);
        let on = |f: f64| -> Vec3 {
            let th = theta1 - f * arc;
            (centre + (dx * th.cos() + dy * th.sin()) * rho).component_mul(s)
        };
        const PIECES: usize = 16;
        let l: f64 = (0..PIECES)
            .map(|k| (on((k + 1) as f64 / PIECES as f64) - on(k as f64 / PIECES as f64)).norm())
            .sum();
        let (x1, x2) = (on(0.0), on(1.0));
        let t1 = (x1 - p).normalize();
        let w = V7::from_column_slice(&[x1.x, x1.y, x1.z, t1.x, t1.y, t1.z, l]);
        (w, (x1 - p).norm() + l + (q - x2).norm())
    }

    /// The cable's path from `p` to `q` (obstacle frame, m; both outside the ellipsoid): the
    /// shortest of the routes the planes of [`WrapEllipsoid::start`] lead to.
    pub fn path(&self, p: &Vec3, q: &Vec3) -> WrapPath {
        self.path_from(p, q, &mut WrapHint::default())
    }

    /// [`WrapEllipsoid::path`] with the shooting started from `hint`'s last solution, if it
    /// has one and it converges (a cable keeps to the route it is on), the cold start's
    /// otherwise; `hint` keeps this solution.
    pub fn path_from(&self, p: &Vec3, q: &Vec3, hint: &mut WrapHint) -> WrapPath {
        if !(self.level(p) > 1.0 && self.level(q) > 1.0) {
            hint.0 = None;
            return WrapPath::not_a_number();
        }
        if self.deepest(p, q).is_none() {
            hint.0 = None;
            return WrapPath::straight(p, q);
        }
        let a = self.a();
        // from the last solution moved to first order by the ends' motion (dw/d(P, Q)), else
        // from the last solution itself, else cold
        let last = hint.0;
        let solved = last
            .and_then(|h| {
                let mut w = h.w + h.dw_p * (p - h.p) + h.dw_q * (q - h.q);
                w[6] = w[6].max(0.0);
                self.solve(&a, w, p, q, WARM_ITERATIONS)
            })
            .or_else(|| last.and_then(|h| self.solve(&a, h.w, p, q, WARM_ITERATIONS)))
            .or_else(|| {
                let w = self.start(p, q)?;
                self.solve(&a, w, p, q, MAX_ITERATIONS)
            });
        let Some((w, shot)) = solved else {
            hint.0 = None;
            return WrapPath::not_a_number();
        };
        let (path, dw) = self.finish(&a, &w, &shot, q);
        hint.0 = dw.map(|(dw_p, dw_q)| Solution {
            w,
            p: *p,
            q: *q,
            dw_p,
            dw_q,
        });
        path
    }

    /// Where along the segment from `p` to `q` (0 at P, 1 at Q) the level is least, if the
    /// segment crosses the ellipsoid's inside there (the nearest point to the centre in the
    /// scaled space, where the ellipsoid is the unit sphere).
    fn deepest(&self, p: &Vec3, q: &Vec3) -> Option<f64> {
        let s = &self.semi_axes;
        let (ph, qh) = (p.component_div(s), q.component_div(s));
        let d = qh - ph;
        let along = (-ph.dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
        ((ph + along * d).norm() < 1.0).then_some(along)
    }

    /// Newton on the shooting's residuals from `w`, at most `iterations` steps, backtracking
    /// on their size with the length kept ≥ 0: the solution and its shot, if it converges
    /// with the cable leaving towards Q.
    fn solve(
        &self,
        a: &Vec3,
        mut w: V7,
        p: &Vec3,
        q: &Vec3,
        iterations: usize,
    ) -> Option<(V7, Shot)> {
        let mut shot = self.shoot(a, &w, p, q);
        for _ in 0..iterations {
            let size = shot.r.amax();
            if size <= TOLERANCE {
                let leaves = (q - shot.end.x).dot(&shot.end.t) > 0.0;
                return leaves.then_some((w, shot));
            }
            let step = shot.jac.lu().solve(&(-shot.r))?;
            let mut lambda = 1.0;
            loop {
                let mut trial = w + step * lambda;
                trial[6] = trial[6].max(0.0);
                let s = self.shoot(a, &trial, p, q);
                if s.r.amax() < size || lambda < 1e-6 {
                    w = trial;
                    shot = s;
                    break;
                }
                lambda *= 0.5;
            }
        }
        None
    }

    /// The path at the shooting's solution `w`: its length, gradient (the envelope theorem),
    /// and Hessian from the tangent points' motion (see the module doc); with the solution's
    /// derivatives in P and Q, dw/dP and dw/dQ (none where the shooting's matrix is singular,
    /// and the path not a number).
    fn finish(&self, a: &Vec3, w: &V7, shot: &Shot, q: &Vec3) -> (WrapPath, Option<(M7x3, M7x3)>) {
        let g = q - shot.end.x;
        let d2 = g.norm();
        let (u_p, u_q) = (shot.u, g / d2);
        // dw/d(P, Q) = −J⁻¹ ∂R/∂(P, Q)
        let mut r_p = M7x3::zeros();
        let mut r_q = M7x3::zeros();
        let proj = (Mat3::identity() - u_p * u_p.transpose()) / shot.d;
        let ax0 = a.component_mul(&Vec3::new(w[0], w[1], w[2]));
        let ax = a.component_mul(&shot.end.x);
        let b = ax.cross(&shot.end.t);
        for i in 0..3 {
            for k in 0..3 {
                r_p[(1 + i, k)] = proj[(i, k)];
            }
            r_p[(4, i)] = -ax0[i];
            r_q[(5, i)] = -ax[i];
            r_q[(6, i)] = b[i];
        }
        let lu = shot.jac.lu();
        let (Some(dw_p), Some(dw_q)) = (lu.solve(&(-r_p)), lu.solve(&(-r_q))) else {
            return (WrapPath::not_a_number(), None);
        };
        let t1_p: Mat3 = dw_p.fixed_view::<3, 3>(0, 0).into_owned();
        let t1_q: Mat3 = dw_q.fixed_view::<3, 3>(0, 0).into_owned();
        let t2_p: Mat3 = shot.end.dx * dw_p;
        let t2_q: Mat3 = shot.end.dx * dw_q;
        let proj_q = (Mat3::identity() - u_q * u_q.transpose()) / d2;
        let i = Mat3::identity();
        let path = WrapPath {
            length: shot.d + w[6] + d2,
            grad: [-u_p, u_q],
            hessian: [
                [proj * (i - t1_p), -(proj * t1_q)],
                [-(proj_q * t2_p), proj_q * (i - t2_q)],
            ],
            contact: [Vec3::new(w[0], w[1], w[2]), shot.end.x],
            arc: u_p.dot(&u_q).clamp(-1.0, 1.0).acos(),
        };
        (path, Some((dw_p, dw_q)))
    }
}

/// A path's last shooting solution, for the next evaluation's start (a run's state, kept in
/// its workspace; empty while the cable does not wrap).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WrapHint(Option<Solution>);

/// A shooting's solution `w` for the ends `p`, `q`, with its derivatives in them.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Solution {
    w: V7,
    p: Vec3,
    q: Vec3,
    dw_p: M7x3,
    dw_q: M7x3,
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.02;

    use super::super::checks::cases;

    fn triaxial() -> WrapEllipsoid {
        WrapEllipsoid {
            semi_axes: Vec3::new(0.025, 0.018, 0.035),
        }
    }

    /// On a sphere the path is the great circle's: L = s_p + R γ + s_q in the plane of P, Q
    /// and the centre, γ = ∠(P, Q) − acos(R/|P|) − acos(R/|Q|).
    #[test]
    fn a_sphere_gives_the_great_circle() {
        let e = WrapEllipsoid {
            semi_axes: Vec3::repeat(R),
        };
        let mut wrapped = 0;
        let mut worst: f64 = 0.0;
        for (p, q) in cases(60) {
            let w = e.path(&p, &q);
            let gamma = p.angle(&q) - (R / p.norm()).acos() - (R / q.norm()).acos();
            if gamma <= 0.0 {
                assert!(!w.wraps() && (w.length - (q - p).norm()).abs() < 1e-15);
                continue;
            }
            wrapped += 1;
            let s = |x: &Vec3| (x.norm_squared() - R * R).sqrt();
            let expect = s(&p) + R * gamma + s(&q);
            worst = worst.max((w.length - expect).abs());
            assert!((w.arc - gamma).abs() < 1e-9, "{} vs {gamma}", w.arc);
            for c in w.contact {
                assert!((c.norm() - R).abs() < 1e-12);
                // in the plane of P, Q and the centre
                assert!(c.dot(&p.cross(&q).normalize()).abs() < 1e-12);
            }
        }
        assert!(wrapped >= 20, "{wrapped} of 60 wrap");
        assert!(
            worst < 3e-11,
            "length within {worst:e} m of the closed form"
        );
    }

    /// The nearest point of the ellipsoid to a point x near it: x_i/(1 + λ a_i) with λ
    /// solving F = 0 (Newton from 0 on the decreasing Σ a_i x_i²/(1 + λ a_i)² − 1; λ < 0
    /// inside).
    fn nearest(e: &WrapEllipsoid, x: &Vec3) -> Vec3 {
        let a = e.a();
        let mut lambda = 0.0;
        for _ in 0..100 {
            let mut f = -1.0;
            let mut df = 0.0;
            for i in 0..3 {
                let g = 1.0 + lambda * a[i];
                f += a[i] * x[i] * x[i] / (g * g);
                df -= 2.0 * a[i] * a[i] * x[i] * x[i] / (g * g * g);
            }
            let step = f / df;
            lambda -= step;
            if step.abs() < 1e-16 {
                break;
            }
        }
        Vec3::new(
            x[0] / (1.0 + lambda * a[0]),
            x[1] / (1.0 + lambda * a[1]),
            x[2] / (1.0 + lambda * a[2]),
        )
    }

    /// A brute-force reference, independent of the shooting: a taut string of K points from P
    /// to Q, started from the straight segment with its points inside pushed out along
    /// `push` (⟂ P Q) onto the surface, relaxed by projected over-relaxation (each point
    /// towards and past its neighbours' midpoint, projected onto the surface where that is
    /// inside), K doubled from
    /// 25 to 193. Its length is the inscribed polyline's, short of the cable's by
    /// ≈ l h²/(24 R²) over the arc l; extrapolated from K = 97 and 193 (Richardson).
    fn string_length(e: &WrapEllipsoid, p: &Vec3, q: &Vec3, push: &Vec3) -> f64 {
        let a = e.a();
        let mut pts: Vec<Vec3> = (0..=24)
            .map(|k| {
                let x = p + (q - p) * (k as f64 / 24.0);
                if e.level(&x) >= 1.0 {
                    return x;
                }
                // the larger root of level(x + t push) = 1
                let (aa, bb, cc) = (
                    push.dot(&a.component_mul(push)),
                    2.0 * x.dot(&a.component_mul(push)),
                    e.level(&x) - 1.0,
                );
                x + push * ((-bb + (bb * bb - 4.0 * aa * cc).sqrt()) / (2.0 * aa))
            })
            .collect();
        let length = |pts: &[Vec3]| pts.windows(2).map(|s| (s[1] - s[0]).norm()).sum::<f64>();
        let mut coarser = f64::NAN;
        loop {
            // projected successive over-relaxation, at the optimal factor for the chain
            let omega = 2.0 / (1.0 + (std::f64::consts::PI / pts.len() as f64).sin());
            for _ in 0..50 * pts.len() {
                let mut moved: f64 = 0.0;
                for i in 1..pts.len() - 1 {
                    let mid = (pts[i - 1] + pts[i + 1]) * 0.5;
                    let y = pts[i] + (mid - pts[i]) * omega;
                    let x = if e.level(&y) < 1.0 { nearest(e, &y) } else { y };
                    moved = moved.max((x - pts[i]).norm());
                    pts[i] = x;
                }
                if moved < 1e-14 {
                    break;
                }
            }
            if pts.len() > 100 {
                // the chords' error goes as h²: Richardson's extrapolation from K/2 and K
                let fine = length(&pts);
                return fine + (fine - coarser) / 3.0;
            }
            coarser = length(&pts);
            let mut finer = Vec::with_capacity(2 * pts.len());
            for k in 0..pts.len() - 1 {
                finer.push(pts[k]);
                finer.push((pts[k] + pts[k + 1]) * 0.5);
            }
            finer.push(*q);
            pts = finer;
        }
    }

    /// On a triaxial ellipsoid (25 × 18 × 35 mm) the path is the shortest taut string's: the
    /// brute-force relaxation's from 12 sides about the segment within 1e-6 relative
    /// (measured 2.6e-7, the string's own error: it shrinks with its points);
    /// the tangent points on the surface, the cable tangent there.
    #[test]
    fn a_triaxial_ellipsoid_matches_a_relaxed_string() {
        let e = triaxial();
        let a = e.a();
        let mut wrapped = 0;
        for (p, q) in cases(24) {
            let w = e.path(&p, &q);
            if !w.wraps() {
                continue;
            }
            wrapped += 1;
            assert!(w.length.is_finite());
            for (c, x) in w.contact.iter().zip([p, q]) {
                // RK4's drift off the surface: 1e-7 of the level is < 1 nm here (3.6e-8 at
                // most, on a wrap of 0.95 rad)
                assert!((e.level(c) - 1.0).abs() < 1e-7, "level {}", e.level(c));
                let n = a.component_mul(c).normalize();
                assert!((x - c).normalize().dot(&n).abs() < 1e-10);
            }
            let axis = (q - p).normalize();
            let e1 = perpendicular(&axis);
            let s = (0..12)
                .map(|k| {
                    let th = std::f64::consts::TAU * k as f64 / 12.0;
                    let push = e1 * th.cos() + axis.cross(&e1) * th.sin();
                    string_length(&e, &p, &q, &push)
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                (w.length - s).abs() < 1e-6 * w.length,
                "{} vs the string's {s}",
                w.length
            );
        }
        assert!(wrapped >= 8, "{wrapped} of 24 wrap");
    }

    /// The gradient and Hessian are the length's derivatives where the cable wraps
    /// ([`super::super::checks::derivatives_match`]).
    #[test]
    fn gradient_and_hessian_match_central_differences() {
        let e = triaxial();
        let mut wrapped = 0;
        for (p, q) in cases(40) {
            if e.path(&p, &q).wraps() {
                wrapped += 1;
                super::super::checks::derivatives_match(&|p, q| e.path(p, q), &p, &q);
            }
        }
        assert!(wrapped >= 10, "{wrapped} of 40 wrap");
    }

    /// A long prolate ellipsoid (semi-axis along z 100 × its radius) wraps like the cylinder of
    /// its radius near its middle: the lengths within 1e-5 relative where both wrap.
    #[test]
    fn a_long_spheroid_is_a_cylinder_near_its_middle() {
        let e = WrapEllipsoid {
            semi_axes: Vec3::new(R, R, 100.0 * R),
        };
        let mut compared = 0;
        for (p, q) in cases(40) {
            let w = e.path(&p, &q);
            if !w.wraps() {
                continue;
            }
            // the side it passes: its tangent point turns about +z or −z from P to Q
            let turn = w.contact[0].cross(&w.contact[1]).z.signum();
            let c = super::super::WrapCylinder {
                radius: R,
                sense: turn,
            }
            .path(&p, &q);
            assert!(c.wraps());
            compared += 1;
            assert!(
                (w.length - c.length).abs() < 1e-5 * c.length,
                "{} vs the cylinder's {}",
                w.length,
                c.length
            );
        }
        assert!(compared >= 10, "{compared} of 40 compared");
    }

    /// At lift-off the wrapped and the straight path meet with their gradients.
    #[test]
    fn lift_off_is_continuous() {
        let e = triaxial();
        super::super::checks::lift_off_is_continuous(&|p, q| e.path(p, q), 0.05);
    }

    /// Warm-started from the last solution, the path is the cold start's (to 1e-12 m and
    /// 1e-9 in its gradient) along a sweep of Q across the wrap and off it; the hint empties
    /// where the cable lifts off.
    #[test]
    fn a_warm_start_gives_the_cold_path() {
        let e = triaxial();
        let p = Vec3::new(0.03, 0.1, 0.0);
        let mut hint = WrapHint::default();
        let mut warm = 0;
        for k in 0..400 {
            let a = -0.2 - 1.6 * k as f64 / 400.0;
            let q = Vec3::new(0.05 * a.cos(), 0.05 * a.sin(), 0.01 + 0.01 * a);
            let had = hint.0.is_some();
            let w = e.path_from(&p, &q, &mut hint);
            let cold = e.path(&p, &q);
            assert!((w.length - cold.length).abs() < 1e-12, "at {a}");
            assert!((w.grad[1] - cold.grad[1]).norm() < 1e-9, "at {a}");
            assert_eq!(hint.0.is_some(), cold.wraps(), "at {a}");
            warm += usize::from(had && cold.wraps());
        }
        assert!(warm > 100, "{warm} warm starts");
    }

    /// An end inside the ellipsoid gives a NaN length, never a path through it.
    #[test]
    fn an_end_inside_is_not_a_number() {
        let e = triaxial();
        let w = e.path(&Vec3::new(0.01, 0.0, 0.0), &Vec3::new(0.0, 0.05, 0.0));
        assert!(w.length.is_nan() && w.grad[0].x.is_nan());
    }
}
