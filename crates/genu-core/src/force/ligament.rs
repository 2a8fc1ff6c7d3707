//! Ligament bundle (Blankevoort et al. 1991; damping after Guess et al. 2010).
//!
//! A tension-only nonlinear spring along a path origin → via points → insertion of length
//! `l = Σ |x_{k+1} − x_k|`, strain `ε = (l − l0)/l0`:
//!
//! ```text
//!     f(ε) = 0                       ε < 0
//!          = k ε² / (4 ε_L)          0 ≤ ε ≤ 2 ε_L      (toe region)
//!          = k (ε − ε_L)             ε > 2 ε_L          (linear region)
//!     F    = max(0, f(ε) + c · dl/dt · STEP(ε, 0, 0, ε_d, 1))
//! ```
//!
//! `k` in N per unit strain, `ε_L = 0.03`, `c` in N·s/m (0.5 N·s/mm = 500 N·s/m), `ε_d = 0.01`.
//! f is C¹ at 2ε_L (both sides k ε_L, slope k). Potential `U = l0 ∫₀^ε f`, i.e.
//! `l0 k ε³/(12 ε_L)` in the toe and `l0 k [(2/3) ε_L² + ((ε − ε_L)² − ε_L²)/2]` beyond.
//! The tension acts on each path point along the adjacent segments: force on point k is
//! `−F ∂l/∂x_k` ([`super::path`]). Zero-load length from a reference strain: `l0 = l_R / (ε_R + 1)`.
//!
//! One segment may wrap over an obstacle fixed to a body ([`super::path::PathState`], as a
//! muscle's does): its length is the cable's shortest path, the obstacle takes the reactions,
//! and with G = −∂l/∂q (the unit tension's generalised force, the obstacle's reactions
//! included) the Jacobian adds `−(dF/dl) G Gᵀ` to K and `−c · STEP(ε) G Gᵀ` to D beside the
//! path's geometric stiffness `F ∂G/∂q`. For every path the damping force's change with the
//! pose through the rate, `c ∂(dl/dt)/∂q`, is left out of K (it vanishes at rest).
//!
//! A wrapped segment's end may enter its obstacle during a run (a converted model's strand
//! whose insertion slides into its wrap ellipsoid). The cable then has no path around it: a
//! bundle slack along the straight segment (`l_straight ≤ l0`) pulls nothing and is reported
//! along it (OpenSim's wraps pass such a path straight); a taut one has no defined force, and
//! its NaN path stops the run with this element named. At assembly an end inside an obstacle
//! is a model error.

use super::path::{self, PathPoint, PathState, Wrap};
use super::{Attachment, Category, EvalContext, ForceElement};
use crate::geometry::wrap::WrapHint;
use crate::math::{step, Vec3};
use crate::mech::loads::Block6;
use crate::mech::Loads;

/// Blankevoort tension `f(ε)` (N) and its slope `df/dε` (N).
pub fn tension(k: f64, eps_l: f64, eps: f64) -> (f64, f64) {
    if eps < 0.0 {
        (0.0, 0.0)
    } else if eps <= 2.0 * eps_l {
        // toe region: f = k ε² / (4 ε_L)
        (k * eps * eps / (4.0 * eps_l), k * eps / (2.0 * eps_l))
    } else {
        // linear region: f = k (ε − ε_L)
        (k * (eps - eps_l), k)
    }
}

/// `∫₀^ε f(e) de` (N, per unit strain): the potential divided by `l0`.
pub fn tension_integral(k: f64, eps_l: f64, eps: f64) -> f64 {
    if eps < 0.0 {
        0.0
    } else if eps <= 2.0 * eps_l {
        k * eps.powi(3) / (12.0 * eps_l)
    } else {
        k * (2.0 / 3.0 * eps_l * eps_l + 0.5 * ((eps - eps_l).powi(2) - eps_l * eps_l))
    }
}

/// Zero-load length from a reference length and strain (thesis eq. 3).
pub fn zero_load_length(l_ref: f64, eps_ref: f64) -> f64 {
    l_ref / (eps_ref + 1.0)
}

/// A ligament bundle.
#[derive(Debug, Clone)]
pub struct Ligament {
    /// Name (e.g. `aMCL`).
    pub name: String,
    /// Stiffness k (N per unit strain).
    pub k: f64,
    /// Zero-load length (m).
    pub l0: f64,
    /// Toe-region strain limit ε_L (0.03).
    pub eps_l: f64,
    /// Damping c (N·s/m).
    pub damping: f64,
    /// Strain over which damping fades in (0.01).
    pub eps_damp: f64,
    /// Origin, via points, insertion.
    pub path: Vec<Attachment>,
    /// A segment wrapping over an obstacle, if any.
    pub wrap: Option<Wrap>,
}

impl Ligament {
    /// Path length (m) for the given states.
    pub fn length(&self, ctx: &EvalContext) -> f64 {
        match &self.wrap {
            None => {
                let pts: Vec<Vec3> = self.path.iter().map(|a| ctx.point(a).0).collect();
                pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
            }
            Some(w) => {
                let pts: Vec<PathPoint> = self.path.iter().map(|a| ctx.point(a)).collect();
                PathState::new(ctx, &pts, Some(w)).length()
            }
        }
    }

    /// The law at length `l` (m) and rate `ldot` (m/s): writes the outputs (force, strain,
    /// length) and adds the potential; where the bundle pulls, returns its tension F, dF/dl
    /// (elastic and the damping's strain fade) and the damping's coefficient c · STEP(ε).
    fn law(
        &self,
        ctx: &EvalContext,
        l: f64,
        ldot: f64,
        loads: &mut Loads,
        out: &mut [f64],
    ) -> Option<(f64, f64, f64)> {
        let eps = (l - self.l0) / self.l0;
        let (f_el, df_el) = tension(self.k, self.eps_l, eps);
        let (fade, dfade) = step(eps, 0.0, 0.0, self.eps_damp, 1.0);
        let c = if ctx.damping { self.damping } else { 0.0 };
        let total = f_el + c * ldot * fade;
        loads.energy += self.l0 * tension_integral(self.k, self.eps_l, eps);
        out[0] = total.max(0.0);
        out[1] = eps;
        out[2] = l * 1e3;
        (total > 0.0).then(|| (total, (df_el + c * ldot * dfade) / self.l0, c * fade))
    }

    /// The wrapped path's loads (see the module doc): its tension at `ctx`, added to `loads`,
    /// and the outputs force, strain, length.
    fn eval_wrapped(
        &self,
        ctx: &EvalContext,
        w: &Wrap,
        hint: &mut WrapHint,
        loads: &mut Loads,
        out: &mut [f64],
    ) {
        let pts: Vec<PathPoint> = self.path.iter().map(|a| ctx.point(a)).collect();
        let ps = PathState::new_from(ctx, &pts, Some(w), hint);
        let l = ps.length();
        if l.is_nan() && w.end_inside(ctx, &pts) {
            // an end inside the obstacle (mid-run; the assembly refuses one) leaves the wrap
            // without a path. A bundle no longer than its slack length along the straight
            // segment pulls nothing, and runs straight through, as OpenSim's wraps do; a
            // taut one keeps the NaN, which the solvers report naming this element
            let straight = PathState::new(ctx, &pts, None).length();
            if straight <= self.l0 {
                self.law(ctx, straight, 0.0, loads, out);
                return;
            }
        }
        let units = ps.unit_forces(&pts);
        // dl/dt = −Gᵀ q̇: each application's unit force against its point's velocity (the
        // obstacle's reactions at their points on the obstacle's body)
        let obstacle = &ctx.states[w.body];
        let ldot: f64 = units
            .iter()
            .enumerate()
            .map(|(i, (_, lever, u))| {
                let v = if i < pts.len() {
                    pts[i].3
                } else {
                    obstacle.point_velocity(lever)
                };
                -u.dot(&v)
            })
            .sum();
        let Some((total, dtdl, cfade)) = self.law(ctx, l, ldot, loads, out) else {
            return;
        };
        ps.add_tension(loads, &pts, total);
        if !loads.want_jacobian {
            return;
        }
        ps.add_jacobian(loads, &pts, total);
        // the tension's own change with the length and its rate: −(dF/dl) G Gᵀ, −c fade G Gᵀ
        let g: Vec<(usize, nalgebra::SVector<f64, 6>)> = units
            .iter()
            .filter_map(|(dof, lever, u)| dof.map(|d| (d, Block6::lever(u, lever))))
            .collect();
        for (a, ga) in &g {
            for (b, gb) in &g {
                for i in 0..6 {
                    for j in 0..6 {
                        let gg = ga[i] * gb[j];
                        loads.k[(a + i, b + j)] -= dtdl * gg;
                        loads.d[(a + i, b + j)] -= cfade * gg;
                    }
                }
            }
        }
    }
}

impl ForceElement for Ligament {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::Ligament
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["force_N", "strain", "length_mm"]
    }
    fn zero_load_length(&self) -> Option<f64> {
        Some(self.l0)
    }
    fn path(&self) -> &[Attachment] {
        &self.path
    }
    fn as_ligament_mut(&mut self) -> Option<&mut Ligament> {
        Some(self)
    }
    fn set_zero_load_length(&mut self, l0: f64) {
        self.l0 = l0;
    }
    fn eval(
        &self,
        ctx: &EvalContext,
        scratch: &mut crate::mech::Scratch,
        loads: &mut Loads,
        out: &mut [f64],
    ) {
        if let Some(w) = &self.wrap {
            return self.eval_wrapped(ctx, w, scratch.get::<WrapHint>(), loads, out);
        }
        let n = self.path.len();
        // paths are short (origin, a few via points, insertion): on the stack up to 8 points
        const STACK: usize = 8;
        let zero = (Vec3::zeros(), Vec3::zeros(), None, Vec3::zeros());
        let (mut pts_stack, mut pts_heap) = ([zero; STACK], Vec::new());
        let pts: &mut [(Vec3, Vec3, Option<usize>, Vec3)] = if n <= STACK {
            &mut pts_stack[..n]
        } else {
            pts_heap.resize(n, zero);
            &mut pts_heap
        };
        for (p, a) in pts.iter_mut().zip(&self.path) {
            *p = ctx.point(a);
        }
        let (mut seg_stack, mut seg_heap) = ([(Vec3::zeros(), 0.0); STACK], Vec::new());
        let segs: &mut [(Vec3, f64)] = if n <= STACK {
            &mut seg_stack[..n - 1]
        } else {
            seg_heap.resize(n - 1, (Vec3::zeros(), 0.0));
            &mut seg_heap
        };
        let l = path::segments(pts, segs);
        let (pts, segs) = (&*pts, &*segs);
        let ldot: f64 = (0..n).map(|k| path::grad(segs, n, k).dot(&pts[k].3)).sum();
        let Some((total, dtdl, cfade)) = self.law(ctx, l, ldot, loads, out) else {
            return;
        };
        path::add_tension(loads, pts, segs, total);
        if !loads.want_jacobian {
            return;
        }
        // F' ∂l/∂x_j, and F ∂²l/∂x∂x
        path::add_jacobian(loads, pts, segs, total, dtdl, cfade);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blankevoort_curve_is_c1_and_matches_its_regions() {
        let (k, el) = (2750.0, 0.03);
        assert_eq!(tension(k, el, -0.01), (0.0, 0.0));
        // toe: k ε²/(4ε_L)
        let (f, _) = tension(k, el, 0.03);
        assert!((f - 2750.0 * 0.0009 / 0.12).abs() < 1e-12);
        // linear: k(ε − ε_L)
        let (f, s) = tension(k, el, 0.1);
        assert!((f - 2750.0 * 0.07).abs() < 1e-9 && s == k);
        // C¹ at 2ε_L: value k ε_L and slope k from both sides
        let (a, sa) = tension(k, el, 0.06 - 1e-12);
        let (b, sb) = tension(k, el, 0.06 + 1e-12);
        assert!((a - k * el).abs() < 1e-6 && (b - k * el).abs() < 1e-6);
        assert!((sa - k).abs() < 1e-6 && (sb - k).abs() < 1e-9);
        // the integral is the antiderivative
        for eps in [0.01, 0.05, 0.06, 0.09] {
            let h = 1e-7;
            let d =
                (tension_integral(k, el, eps + h) - tension_integral(k, el, eps - h)) / (2.0 * h);
            assert!((d - tension(k, el, eps).0).abs() < 1e-5, "{eps}");
        }
        assert!((zero_load_length(103.0, 0.03) - 100.0).abs() < 1e-12);
    }
}
