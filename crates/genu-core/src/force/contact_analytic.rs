//! Hertz-type contact (thesis eq. 5, the law of [`super::contact_hertz`]) between the
//! parametric implant's insert half (body A) and its condyle (body B, fixed), at the deepest
//! point of the analytic surfaces ([`crate::geometry::implant_surface`]) instead of a sampled
//! and interpolated one.
//!
//! **Penetration.** δ = max_s g(s), g(s) = −sd_B(X(s)) over the insert half's surface
//! coordinates s = (x, z) ([`deepest`]), warm-started from the last evaluation's maximiser
//! (from the dish centre in a fresh [`crate::mech::Workspace`]). One peak: the one the ascent follows.
//!
//! **Forces** (as the sampled contact's, for one point): F = max(0, K δ^e + STEP(δ, 0, 0,
//! δ_max, C_max) δ̇) along the condyle's outward normal n at the point x = X(s*) fixed in A,
//! from the potential U = K δ^(e+1)/(e+1). With a = −∂δ/∂q = (n, r × n) (the envelope
//! theorem: the point fixed in A; the generalised force's direction) the stiffness is
//!
//! ```text
//!     −K e δ^(e−1) a aᵀ − F (g_qq − g_qs G⁻¹ g_sq),    G = ∇²_s g,
//!     ∂(∇_s g)_k/∂q = −(H X_k, r × (H X_k) + X_k × n)
//! ```
//!
//! (g_qq the point's own: the condyle's curvature H and the lever's turning; g_qs the
//! maximiser's motion with the pose, X_k the surface tangents turning with A; over the axes
//! not held at the half's border). Friction ([`super::friction`]) acts at x.

use super::contact_hertz::{HertzParams, HERTZ_OUTPUTS};
use super::contact_terms::{add_friction_jacobians, add_maximiser_motion, outer, FrictionTerms};
use super::friction::Friction;
use super::{Category, ContactPair, EvalContext, ForceElement};
use crate::geometry::implant_surface::{deepest, CondyleSurface, InsertSurface};
use crate::math::{Mat3, Vec3};
use crate::mech::loads::{Mat12, PointSum, Vec12};
use crate::mech::{BodyId, Loads, Pose, Scratch};

/// An insert half ↔ condyle contact of the parametric implant, in closed form.
#[derive(Debug)]
pub struct AnalyticHertz {
    /// Name (e.g. `medial`).
    pub name: String,
    /// The insert's body (A).
    pub body_a: BodyId,
    /// The insert part's frame in A's centre-of-mass frame.
    pub a_from_insert: Pose,
    /// The condyle's body (B; fixed).
    pub body_b: BodyId,
    /// The femoral component part's frame in B's centre-of-mass frame.
    pub b_from_condyle: Pose,
    /// The condyle's surface (femoral component frame).
    pub condyle: CondyleSurface,
    /// The insert half's surface (insert frame).
    pub insert: InsertSurface,
    /// Contact law.
    pub params: HertzParams,
    /// Friction, if any.
    pub friction: Option<Friction>,
}

/// The run's warm start of an [`AnalyticHertz`]: the last maximiser (insert surface
/// coordinates, m), none before the first evaluation.
#[derive(Debug, Default)]
struct Seed(Option<[f64; 2]>);

impl AnalyticHertz {
    /// Creates the contact.
    pub fn new(
        pair: ContactPair,
        a_from_insert: Pose,
        b_from_condyle: Pose,
        condyle: CondyleSurface,
        insert: InsertSurface,
        params: HertzParams,
        friction: Option<Friction>,
    ) -> AnalyticHertz {
        let ContactPair {
            name,
            body_a,
            body_b,
        } = pair;
        AnalyticHertz {
            name,
            body_a,
            a_from_insert,
            body_b,
            b_from_condyle,
            condyle,
            insert,
            params,
            friction,
        }
    }

    /// The insert's frame in the condyle's, and each in the world, at these states.
    fn frames(&self, ctx: &EvalContext) -> (Pose, Pose, Pose) {
        let ta = ctx.states[self.body_a]
            .world_from_body
            .compose(&self.a_from_insert);
        let tb = ctx.states[self.body_b]
            .world_from_body
            .compose(&self.b_from_condyle);
        (tb.inverse().compose(&ta), ta, tb)
    }
}

impl ForceElement for AnalyticHertz {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::Contact
    }
    fn outputs(&self) -> Vec<&'static str> {
        HERTZ_OUTPUTS.to_vec()
    }
    fn sampled_body(&self) -> Option<BodyId> {
        Some(self.body_a)
    }
    fn clearance(&self, ctx: &EvalContext, _scratch: &mut Scratch, _below: f64) -> Option<f64> {
        let (t, _, _) = self.frames(ctx);
        let d = deepest(&self.condyle, &self.insert, &t, [0.0, self.insert.zc]);
        Some(-d.field.depth)
    }

    fn eval(&self, ctx: &EvalContext, scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        out.fill(0.0);
        let (t, ta, tb) = self.frames(ctx);
        let seed = {
            let Seed(s) = scratch.get::<Seed>();
            let d = deepest(
                &self.condyle,
                &self.insert,
                &t,
                s.unwrap_or([0.0, self.insert.zc]),
            );
            *s = Some(d.s);
            d
        };
        let f = seed.field;
        let delta = f.depth;
        if delta <= 0.0 {
            return;
        }
        let (sa, sb) = (&ctx.states[self.body_a], &ctx.states[self.body_b]);
        let (da, db) = (ctx.bodies[self.body_a].dof, ctx.bodies[self.body_b].dof);
        // world: the point (fixed in A), the normal, the curvature and the tangents
        let x = ta.apply(&f.point);
        let n = tb.r * f.normal;
        let h = tb.r * f.curvature * tb.r.transpose();
        let tangents = [tb.r * f.tangents[0], tb.r * f.tangents[1]];
        let (ra, rb) = (x - sa.world_from_body.p, x - sb.world_from_body.p);
        // a = −∂δ/∂q: the generalised force's direction per unit F_n (B's half, for the
        // relative velocity, is the fixed condyle's)
        let ta_n = ra.cross(&n);
        let tb_n = rb.cross(&n);
        let a = Vec12::from_column_slice(&[
            n.x, n.y, n.z, ta_n.x, ta_n.y, ta_n.z, -n.x, -n.y, -n.z, -tb_n.x, -tb_n.y, -tb_n.z,
        ]);
        let HertzParams { k, e, .. } = self.params;
        let (fn_total, cstep) = self.params.normal_force(ctx, (sa, sb), &a, delta, loads);
        let jac = loads.want_jacobian;
        // the point force F n at x, with its curvature stiffness F H (B fixed)
        let mut unit = PointSum::default();
        if jac {
            unit.add(&ra, &n, &h);
        } else {
            unit.add_force(&ra, &n);
        }
        // (B is fixed: the model refuses a moving condyle, so B takes no loads)
        unit.scaled(fn_total).apply(loads, da);
        // friction at the point
        let mut f_fric = Vec3::zeros();
        let mut fric_jac = Mat3::zeros();
        if let Some(fr) = &self.friction.map(|f| {
            if ctx.stiction {
                f
            } else {
                f.without_stiction()
            }
        }) {
            let vrel = sa.point_velocity(&ra) - sb.point_velocity(&rb);
            let pt = Mat3::identity() - n * n.transpose();
            let (ft, j) = fr.force(fn_total, &(pt * vrel));
            f_fric = ft;
            fric_jac = j * pt;
            loads.force_q(da, &ra, &ft);
            loads.force_q(db, &rb, &(-ft));
        }
        let xa = sa.world_from_body.inverse_apply(&x);
        let na = sa.world_from_body.r.transpose() * n;
        out[..HERTZ_OUTPUTS.len()].copy_from_slice(&[
            fn_total,
            delta * 1e3,
            xa.x * 1e3,
            xa.y * 1e3,
            xa.z * 1e3,
            f_fric.norm(),
            na.x,
            na.y,
            na.z,
        ]);
        if !jac || fn_total <= 0.0 {
            return;
        }
        // −K e δ^(e−1) a aᵀ, and the maximiser's motion F C G⁻¹ Cᵀ over the free axes, with
        // C_k = (H X_k, r × (H X_k) + X_k × n) (A's half; B is fixed)
        let nn = 6;
        let mut kk = Mat12::zeros();
        outer(&mut kk, -(k * e * delta.powf(e - 1.0)), &a, &a, nn);
        let c: [Vec12; 2] = tangents.map(|xk| {
            let hx = h * xk;
            let rot = ra.cross(&hx) + xk.cross(&n);
            let mut v = Vec12::zeros();
            v.fixed_rows_mut::<3>(0).copy_from(&hx);
            v.fixed_rows_mut::<3>(3).copy_from(&rot);
            v
        });
        add_maximiser_motion(&mut kk, fn_total, &c, f.hess, seed.held.map(|h| !h), nn);
        Loads::add_pair(&mut loads.k, [da, None], &kk);
        if cstep != 0.0 {
            let mut dd = Mat12::zeros();
            outer(&mut dd, -cstep, &a, &a, nn);
            Loads::add_pair(&mut loads.d, [da, None], &dd);
        }
        if self.friction.is_some() {
            let terms = FrictionTerms {
                levers: [&ra, &rb],
                f_fric: &f_fric,
                fric_jac: &fric_jac,
                abar: &a,
                cstep,
                fn_total,
                dfn_dpos: k * e * delta.powf(e - 1.0),
            };
            add_friction_jacobians(loads, [da, db], &terms, nn);
        }
    }
}
