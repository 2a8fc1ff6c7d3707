//! The path of a tension element (a ligament bundle, a muscle): straight segments between its
//! attachment points x_0 … x_{n−1} (origin, via points, insertion), of length
//! `l = Σ |x_{k+1} − x_k|` with `∂l/∂x_k = u_{k−1} − u_k` (u_k the unit direction of segment k,
//! none beyond the ends). A tension T acts on each point as −T ∂l/∂x_k; its Jacobian is
//!
//! ```text
//!     ∂f_k/∂x_j = −T' ∂l/∂x_k ∂l/∂x_jᵀ − T ∂²l/∂x_k∂x_j,
//!     ∂²l/∂x_k∂x_j = ± (I − u_s u_sᵀ)/l_s   over the segments s both points are on
//!                     (+ for k = j, − for the segment's other end)
//! ```
//!
//! with T' = dT/dl, and a velocity term −c ∂l/∂x_k ∂l/∂x_jᵀ for a tension c dl/dt.

use crate::math::{Mat3, Vec3};
use crate::mech::Loads;

/// A path point as [`crate::force::EvalContext::point`] gives it: world position, lever from
/// its body's centre of mass, the body's dof offset, velocity.
pub type PathPoint = (Vec3, Vec3, Option<usize>, Vec3);

/// Fills `segs` (one fewer than `pts`) with each segment's unit direction and length; returns
/// the path's length (m).
#[inline]
pub fn segments(pts: &[PathPoint], segs: &mut [(Vec3, f64)]) -> f64 {
    let mut l = 0.0;
    for (k, seg) in segs.iter_mut().enumerate() {
        let d = pts[k + 1].0 - pts[k].0;
        let len = d.norm();
        l += len;
        *seg = (d / len, len);
    }
    l
}

/// `∂l/∂x_k` for point `k` of `n` (`segs` from [`segments`]).
#[inline]
pub fn grad(segs: &[(Vec3, f64)], n: usize, k: usize) -> Vec3 {
    let prev = if k > 0 { segs[k - 1].0 } else { Vec3::zeros() };
    let next = if k < n - 1 { segs[k].0 } else { Vec3::zeros() };
    prev - next
}

/// Adds tension `t`'s forces −t ∂l/∂x_k at the points (with their levers' geometric stiffness).
#[inline]
pub fn add_tension(loads: &mut Loads, pts: &[PathPoint], segs: &[(Vec3, f64)], t: f64) {
    let n = pts.len();
    for (k, p) in pts.iter().enumerate() {
        loads.force_at(p.2, &p.1, &(-t * grad(segs, n, k)));
    }
}

/// Adds the Jacobian of tension `t` with slope `dtdl` (N/m) and velocity coefficient
/// `damping` (N·s/m, 0 for none) over every pair of points on bodies with degrees of freedom.
pub fn add_jacobian(
    loads: &mut Loads,
    pts: &[PathPoint],
    segs: &[(Vec3, f64)],
    t: f64,
    dtdl: f64,
    damping: f64,
) {
    let n = pts.len();
    for k in (0..n).filter(|&k| pts[k].2.is_some()) {
        for j in (0..n).filter(|&j| pts[j].2.is_some()) {
            let gk = grad(segs, n, k);
            let gj = grad(segs, n, j);
            let mut kx = -dtdl * gk * gj.transpose();
            for (s, seg) in segs.iter().enumerate().take(n - 1) {
                let on_k = k == s || k == s + 1;
                let on_j = j == s || j == s + 1;
                if on_k && on_j {
                    let p = (Mat3::identity() - seg.0 * seg.0.transpose()) / seg.1;
                    kx -= if k == j { t * p } else { -t * p };
                }
            }
            loads.stiffness_pp(pts[k].2, &pts[k].1, pts[j].2, &pts[j].1, &kx);
            if damping != 0.0 {
                let cx = -damping * gk * gj.transpose();
                loads.damping_pp(pts[k].2, &pts[k].1, pts[j].2, &pts[j].1, &cx);
            }
        }
    }
}
