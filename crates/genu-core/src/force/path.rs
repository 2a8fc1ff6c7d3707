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

use super::EvalContext;
use crate::geometry::wrap::{WrapHint, WrapObstacle};
use crate::math::{Mat3, Vec3};
use crate::mech::{BodyId, Loads, Pose};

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

/// A path's segment that wraps over an obstacle fixed to a body (the cable's shortest path,
/// [`crate::geometry::wrap`]): which segment, the body, the obstacle's frame in that body's
/// COM frame, its shape.
#[derive(Debug, Clone)]
pub struct Wrap {
    /// The wrapped segment: between path points `segment` and `segment + 1`.
    pub segment: usize,
    /// The body carrying the obstacle.
    pub body: BodyId,
    /// The obstacle's frame (a cylinder's axis along z, an ellipsoid's semi-axes along x, y,
    /// z) in the body's COM frame (m).
    pub body_from_obstacle: Pose,
    /// The obstacle.
    pub obstacle: WrapObstacle,
}

impl Wrap {
    /// Whether an end of the wrapped segment (path points `segment`, `segment + 1` of `pts`,
    /// world) lies inside the obstacle or on its surface at `ctx`'s state: there the cable has
    /// no shortest path around it ([`crate::geometry::wrap::WrapPath::not_a_number`]).
    pub fn end_inside(&self, ctx: &EvalContext, pts: &[PathPoint]) -> bool {
        let world_from_obstacle = ctx.states[self.body]
            .world_from_body
            .compose(&self.body_from_obstacle);
        [pts[self.segment].0, pts[self.segment + 1].0]
            .iter()
            .any(|x| {
                self.obstacle
                    .contains(&world_from_obstacle.inverse_apply(x))
            })
    }
}

/// A path at one state, possibly wrapping one segment over an obstacle: each segment's unit
/// directions at its two ends (equal for a straight one) and length, and the wrapped one's
/// world Hessian blocks and obstacle body. `∂l/∂x_k = u_end(k − 1) − u_start(k)`; the
/// obstacle takes what the cable's forces leave: at the wrapped segment's ends, as reactions
/// of the forces there (a contact pair each, whose force turns with the obstacle).
#[derive(Debug, Clone)]
pub struct PathState {
    /// Per segment: unit direction at its start, at its end, length (m).
    pub segs: Vec<(Vec3, Vec3, f64)>,
    /// The wrapped segment: its index, ∂²l/∂x_a∂x_b blocks (world, 1/m), the obstacle body's
    /// dof offset and COM (world), and the tangent points (world).
    pub wrapped: Option<WrappedSegment>,
}

/// A wrapped segment at one state (see [`PathState`]).
#[derive(Debug, Clone)]
pub struct WrappedSegment {
    /// Segment index.
    pub segment: usize,
    /// ∂²l/∂x_a², ∂²l/∂x_a∂x_b, ∂²l/∂x_b∂x_a, ∂²l/∂x_b² (world, 1/m).
    pub hessian: [[Mat3; 2]; 2],
    /// The obstacle body's dof offset.
    pub dof: Option<usize>,
    /// The obstacle body's centre of mass (world).
    pub com: Vec3,
    /// Where the cable touches the obstacle (world); its segment's ends when it does not.
    pub contact: [Vec3; 2],
    /// Wrap angle (rad).
    pub arc: f64,
}

impl PathState {
    /// The path through `pts` at `ctx`'s state, with `wrap` (if any) over its obstacle.
    pub fn new(ctx: &EvalContext, pts: &[PathPoint], wrap: Option<&Wrap>) -> PathState {
        PathState::new_from(ctx, pts, wrap, &mut WrapHint::default())
    }

    /// [`PathState::new`], the wrap's path warm-started from `hint` (a run's state), which
    /// keeps this one's.
    pub fn new_from(
        ctx: &EvalContext,
        pts: &[PathPoint],
        wrap: Option<&Wrap>,
        hint: &mut WrapHint,
    ) -> PathState {
        let mut segs: Vec<(Vec3, Vec3, f64)> = (0..pts.len() - 1)
            .map(|k| {
                let d = pts[k + 1].0 - pts[k].0;
                let l = d.norm();
                (d / l, d / l, l)
            })
            .collect();
        let wrapped = wrap.map(|w| {
            let s = &ctx.states[w.body];
            let world_from_obstacle = s.world_from_body.compose(&w.body_from_obstacle);
            let local = |x: &Vec3| world_from_obstacle.inverse_apply(x);
            let (a, b) = (pts[w.segment].0, pts[w.segment + 1].0);
            let path = w.obstacle.path_from(&local(&a), &local(&b), hint);
            let r = world_from_obstacle.r;
            segs[w.segment] = (-(r * path.grad[0]), r * path.grad[1], path.length);
            let world = |m: &Mat3| r * m * r.transpose();
            WrappedSegment {
                segment: w.segment,
                hessian: [
                    [world(&path.hessian[0][0]), world(&path.hessian[0][1])],
                    [world(&path.hessian[1][0]), world(&path.hessian[1][1])],
                ],
                dof: ctx.bodies[w.body].dof,
                com: s.world_from_body.p,
                contact: path.contact.map(|c| world_from_obstacle.apply(&c)),
                arc: path.arc,
            }
        });
        PathState { segs, wrapped }
    }

    /// The path's length (m).
    pub fn length(&self) -> f64 {
        self.segs.iter().map(|s| s.2).sum()
    }

    /// `∂l/∂x_k` for point `k`.
    pub fn grad(&self, k: usize) -> Vec3 {
        let n = self.segs.len() + 1;
        let prev = if k > 0 {
            self.segs[k - 1].1
        } else {
            Vec3::zeros()
        };
        let next = if k < n - 1 {
            self.segs[k].0
        } else {
            Vec3::zeros()
        };
        prev - next
    }

    /// The generalised forces of a unit tension: (dof, lever, force) per application — the
    /// path points' `−∂l/∂x_k`, and the obstacle's reactions at the wrapped segment's ends.
    pub fn unit_forces(&self, pts: &[PathPoint]) -> Vec<(Option<usize>, Vec3, Vec3)> {
        let mut v: Vec<(Option<usize>, Vec3, Vec3)> = pts
            .iter()
            .enumerate()
            .map(|(k, p)| (p.2, p.1, -self.grad(k)))
            .collect();
        if let Some(w) = &self.wrapped {
            let (a, b) = (w.segment, w.segment + 1);
            // the force at a from this segment alone is +u_start, at b −u_end; O takes minus
            v.push((w.dof, pts[a].0 - w.com, -self.segs[a].0));
            v.push((w.dof, pts[b].0 - w.com, self.segs[a].1));
        }
        v
    }

    /// Adds tension `t`'s forces, with their levers' geometric stiffness, and the obstacle's
    /// reactions (their stiffness is [`PathState::add_jacobian`]'s).
    pub fn add_tension(&self, loads: &mut Loads, pts: &[PathPoint], t: f64) {
        for (k, p) in pts.iter().enumerate() {
            loads.force_at(p.2, &p.1, &(-t * self.grad(k)));
        }
        for (dof, lever, f) in self.unit_forces(pts).into_iter().skip(pts.len()) {
            loads.force_q(dof, &lever, &(t * f));
        }
    }

    /// Adds the Jacobian of a tension `t` that does not depend on the path (a muscle's):
    /// the straight segments' `−t ∂²l/∂x²`, and for the wrapped one two contact pairs (its
    /// ends against the obstacle) with `∂f_a/∂u_b = −t ∂²l/∂x_a∂x_b`, the forces turning with
    /// the obstacle.
    pub fn add_jacobian(&self, loads: &mut Loads, pts: &[PathPoint], t: f64) {
        for (s, seg) in self.segs.iter().enumerate() {
            let (a, b) = (&pts[s], &pts[s + 1]);
            match &self.wrapped {
                Some(w) if w.segment == s => {
                    let ends = [a, b];
                    let forces = [t * seg.0, -t * seg.1];
                    let lever_o = [a.0 - w.com, b.0 - w.com];
                    for i in 0..2 {
                        let fx = crate::math::skew(&forces[i]);
                        // the force turns with the obstacle, its lever on O moves with A's point
                        loads.stiffness_prot(ends[i].2, &ends[i].1, w.dof, &(-fx));
                        loads.stiffness_prot(w.dof, &lever_o[i], w.dof, &fx);
                        loads.lever_on_b(ends[i].2, &ends[i].1, w.dof, &fx);
                        for j in 0..2 {
                            let kx = -t * w.hessian[i][j];
                            let (di, ri, dj, rj) = (ends[i].2, &ends[i].1, ends[j].2, &ends[j].1);
                            loads.stiffness_pp(di, ri, dj, rj, &kx);
                            loads.stiffness_pp(di, ri, w.dof, &lever_o[j], &(-kx));
                            loads.stiffness_pp(w.dof, &lever_o[i], dj, rj, &(-kx));
                            loads.stiffness_pp(w.dof, &lever_o[i], w.dof, &lever_o[j], &kx);
                        }
                    }
                }
                _ => {
                    let p = t * (Mat3::identity() - seg.0 * seg.0.transpose()) / seg.2;
                    loads.stiffness_pp(a.2, &a.1, a.2, &a.1, &(-p));
                    loads.stiffness_pp(a.2, &a.1, b.2, &b.1, &p);
                    loads.stiffness_pp(b.2, &b.1, a.2, &a.1, &p);
                    loads.stiffness_pp(b.2, &b.1, b.2, &b.1, &(-p));
                }
            }
        }
    }
}
