//! Hertz-type compliant contact (ADAMS IMPACT; Hunt & Crossley 1975) between a sampled
//! surface on body A (the softer part: an insert half) and a target body B (a closed mesh or
//! an analytic shape).
//!
//! Each sample point p_i of A penetrates B by δ_i = −sd_B(p_i). The patch's penetration is a
//! smooth maximum over the penetrating samples,
//!
//! ```text
//!     δ = τ ln(1 + Σ_{δ_i>0} (exp(δ_i/τ) − 1)),      w_i = ∂δ/∂δ_i = exp(δ_i/τ) / (1 + Σ …)
//! ```
//!
//! continuous as samples enter or leave contact, equal to δ_i for a single sample. τ must be
//! small against the depth difference between neighbouring samples, or the maximum
//! overshoots by up to τ ln N: physics.md suggests ≈ 1 µm, but with the TKA insert's 0.25 mm
//! sampling on its ≈ 120 mm effective radius neighbours differ by ≈ 0.26 µm, so model files
//! default to τ = 0.25 µm (tests/hertz_contact.rs measures the overshoot). The elastic force derives from the potential `U = K δ^(e+1)/(e+1)`: forces
//! `K δ^e w_i n_i` at the samples, n_i the target's outward normal (conservative, symmetric
//! Jacobian). Damping and the normal force (thesis eq. 5):
//!
//! ```text
//!     F_n = max(0, K δ^e + STEP(δ, 0, 0, δ_max, C_max) · δ̇),     δ̇ = Σ w_i δ̇_i
//! ```
//!
//! distributed with the same weights. Friction ([`super::friction`]) acts at the contact
//! point (weighted centroid of the samples) against the tangential slip there.
//!
//! Samples are searched through [`SampleSearch`] (exact candidate lists with a skin).

use super::friction::Friction;
use super::{Category, EvalContext, ForceElement};
use crate::geometry::target::Target;
use crate::math::{skew, step, Mat3, Vec3};
use crate::mech::loads::{point_jt, Mat12, Vec12};
use super::search::SampleSearch;
use crate::mech::Loads;

/// Contact parameters (SI).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HertzParams {
    /// Stiffness K (N/m^e).
    pub k: f64,
    /// Exponent e.
    pub e: f64,
    /// Maximum damping C_max (N·s/m).
    pub c_max: f64,
    /// Penetration at which damping is full, δ_max (m).
    pub d_max: f64,
    /// Smooth-maximum temperature τ (m).
    pub tau: f64,
}

/// A sampled-surface ↔ target contact.
#[derive(Debug)]
pub struct HertzContact {
    /// Name (e.g. `medial_contact`).
    pub name: String,
    /// Body carrying the samples (A).
    pub body_a: usize,
    /// Samples, COM-relative coordinates of A (m).
    pub samples: Vec<Vec3>,
    /// Target body (B).
    pub body_b: usize,
    /// Target geometry in B's geometry frame.
    pub target: Target,
    /// B's centre of mass in its geometry frame (m): target point = local + this.
    pub target_com: Vec3,
    /// Contact law.
    pub params: HertzParams,
    /// Friction, if any.
    pub friction: Option<Friction>,
    /// Candidate search over the samples.
    pub search: SampleSearch,
}

impl HertzContact {
    /// Creates the contact (smooth target distance, 1 mm candidate skin).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: String,
        body_a: usize,
        samples: Vec<Vec3>,
        body_b: usize,
        target: Target,
        target_com: Vec3,
        params: HertzParams,
        friction: Option<Friction>,
    ) -> HertzContact {
        let search = SampleSearch::new(&samples, 1e-3, true);
        HertzContact { name, body_a, samples, body_b, target, target_com, params, friction, search }
    }
}

/// Output columns of a Hertz contact.
pub const HERTZ_OUTPUTS: [&str; 9] = [
    "force_N",
    "penetration_mm",
    "point_x_mm",
    "point_y_mm",
    "point_z_mm",
    "friction_N",
    "normal_x",
    "normal_y",
    "normal_z",
];

impl ForceElement for HertzContact {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::Contact
    }
    fn outputs(&self) -> Vec<&'static str> {
        HERTZ_OUTPUTS.to_vec()
    }
    fn reset(&self) {
        self.search.reset();
    }
    fn clearance(&self, ctx: &EvalContext) -> Option<f64> {
        let rel = ctx.relative_pose(self.body_b, self.body_a);
        Some(self.search.clearance(&self.samples, &self.target, &self.target_com, &rel))
    }

    fn eval(&self, ctx: &EvalContext, loads: &mut Loads, out: &mut [f64]) {
        out.fill(0.0);
        let sa = &ctx.states[self.body_a];
        let sb = &ctx.states[self.body_b];
        let (da, db) = (ctx.bodies[self.body_a].dof, ctx.bodies[self.body_b].dof);
        let rel = ctx.relative_pose(self.body_b, self.body_a);
        let hits = self.search.hits(&self.samples, &self.target, &self.target_com, &rel, &sb.pose.r, Some(40.0 * self.params.tau));
        if hits.is_empty() {
            return;
        }
        let HertzParams { k, e, c_max, d_max, tau } = self.params;
        // smooth maximum, shifted for range: δ = m + τ ln(exp(−m/τ) + Σ (exp((δ_i−m)/τ) − exp(−m/τ)))
        let m = hits.iter().map(|h| h.depth).fold(0.0, f64::max);
        let base = (-m / tau).exp();
        let ex: Vec<f64> = hits.iter().map(|h| ((h.depth - m) / tau).exp()).collect();
        let denom = base + ex.iter().map(|x| x - base).sum::<f64>();
        let delta = m + tau * denom.ln();
        let w: Vec<f64> = ex.iter().map(|x| x / denom).collect();
        // per-sample geometry
        let mut abar = Vec12::zeros();
        let mut xc = Vec3::zeros();
        let mut wsum = 0.0;
        let mut ddot = 0.0;
        let mut js = Vec::with_capacity(hits.len());
        for (h, &wi) in hits.iter().zip(&w) {
            let ra = sa.pose.r * self.samples[h.idx as usize];
            let x = sa.pose.p + ra;
            let rb = x - sb.pose.p;
            let vrel = sa.point_velocity(&ra) - sb.point_velocity(&rb);
            ddot += wi * (-h.n.dot(&vrel));
            let mut jh = nalgebra::SMatrix::<f64, 12, 3>::zeros();
            jh.fixed_view_mut::<6, 3>(0, 0).copy_from(&point_jt(&ra));
            jh.fixed_view_mut::<6, 3>(6, 0).copy_from(&(-point_jt(&rb)));
            let a = jh * h.n;
            abar += wi * a;
            xc += wi * x;
            wsum += wi;
            js.push((ra, rb, jh, a));
        }
        xc /= wsum;
        let kde = k * delta.powf(e);
        let (cstep, _) = if ctx.damping { step(delta, 0.0, 0.0, d_max, c_max) } else { (0.0, 0.0) };
        let fn_total = (kde + cstep * ddot).max(0.0);
        loads.energy += k * delta.powf(e + 1.0) / (e + 1.0);
        let mut nsum = Vec3::zeros();
        for ((h, &wi), (ra, rb, _, _)) in hits.iter().zip(&w).zip(&js) {
            let f = fn_total * wi * h.n;
            nsum += wi * h.n;
            loads.force_at(da, ra, &f);
            loads.force_q(db, rb, &(-f));
        }
        let nbar = nsum.normalize();
        // friction at the contact point
        let mut f_fric = Vec3::zeros();
        let mut fric_jac = Mat3::zeros();
        let (rca, rcb) = (xc - sa.pose.p, xc - sb.pose.p);
        if let Some(fr) = &self.friction.map(|f| if ctx.stiction { f } else { f.without_stiction() }) {
            let vrel = sa.point_velocity(&rca) - sb.point_velocity(&rcb);
            let pt = Mat3::identity() - nbar * nbar.transpose();
            let vt = pt * vrel;
            let (ft, jac) = fr.force(fn_total, &vt);
            f_fric = ft;
            fric_jac = jac * pt;
            loads.force_q(da, &rca, &ft);
            loads.force_q(db, &rcb, &(-ft));
        }
        let xc_a = sa.pose.inverse_apply(&xc);
        out[0] = fn_total;
        out[1] = delta * 1e3;
        out[2] = xc_a.x * 1e3;
        out[3] = xc_a.y * 1e3;
        out[4] = xc_a.z * 1e3;
        out[5] = f_fric.norm();
        let n_a = sa.pose.r.transpose() * nbar;
        out[6] = n_a.x;
        out[7] = n_a.y;
        out[8] = n_a.z;
        if !loads.want_jacobian || fn_total <= 0.0 {
            return;
        }
        // stiffness: −K e δ^(e−1) ā āᵀ − (F/τ)(Σ w a aᵀ − ā āᵀ) + F Σ w Ĵ H Ĵᵀ (F = F_n; the
        // damping term's position derivative is neglected, see the module doc of `force`)
        let mut kk: Mat12 = -(k * e * delta.powf(e - 1.0)) * abar * abar.transpose();
        let mut spread = Mat12::zeros();
        for ((h, &wi), (_, _, jh, a)) in hits.iter().zip(&w).zip(&js) {
            spread += wi * (a * a.transpose());
            kk += (fn_total * wi) * (jh * h.h * jh.transpose());
        }
        kk -= (fn_total / tau) * (spread - abar * abar.transpose());
        Loads::add_pair(&mut loads.k, [da, db], &kk);
        // field rotation (forces turn with B: ∂f_i/∂θ_B = −[f_i]×) and B's lever, which
        // moves with the sample on A: ∂τ_B = [f]× (J_a Δ_A − δp_B)
        for ((h, &wi), (ra, rb, _, _)) in hits.iter().zip(&w).zip(&js) {
            let fx = skew(&(fn_total * wi * h.n));
            loads.stiffness_prot(da, ra, db, &(-fx));
            loads.stiffness_prot(db, rb, db, &fx);
            loads.lever_on_b(da, ra, db, &fx);
        }
        // damping: D = −S ā āᵀ
        let dd: Mat12 = -cstep * abar * abar.transpose();
        Loads::add_pair(&mut loads.d, [da, db], &dd);
        if self.friction.is_some() {
            // the friction force scales with F_n, whose velocity derivative is −S āᵀ
            let mut gc = Vec12::zeros();
            gc.fixed_rows_mut::<6>(0).copy_from(&(point_jt(&rca) * f_fric));
            gc.fixed_rows_mut::<6>(6).copy_from(&(-(point_jt(&rcb) * f_fric)));
            let df: Mat12 = -(cstep / fn_total) * gc * abar.transpose();
            Loads::add_pair(&mut loads.d, [da, db], &df);
            // and its position derivative through F_n: ∂F_n/∂Δ = −K e δ^(e−1) ā
            let dk: Mat12 = -(k * e * delta.powf(e - 1.0) / fn_total) * gc * abar.transpose();
            Loads::add_pair(&mut loads.k, [da, db], &dk);
            loads.damping_pp(da, &rca, da, &rca, &fric_jac);
            loads.damping_pp(da, &rca, db, &rcb, &(-fric_jac));
            loads.damping_pp(db, &rcb, da, &rca, &(-fric_jac));
            loads.damping_pp(db, &rcb, db, &rcb, &fric_jac);
        }
    }
}
