//! The terms the point contacts share — one point of contact ([`PointElement`]: an
//! elastic-foundation element, a sphere) — and the stiffness and friction terms the two Hertz
//! contacts share (the sampled one,
//! [`super::contact_hertz`], and the analytic one, [`super::contact_analytic`]): outer
//! products on the leading block of a body pair's 12 × 12 matrix, a maximiser's motion with
//! the pose, and friction's dependence on the normal force and the slip.

use super::friction::Friction;
use crate::math::{Mat3, Vec3};
use crate::mech::loads::{point_jt, Mat12, PairSums, TurnSums, Vec12};
use crate::mech::Loads;

/// m += s x yᵀ on the leading `n` × `n` block.
#[inline]
pub(crate) fn outer(m: &mut Mat12, s: f64, x: &Vec12, y: &Vec12, n: usize) {
    for j in 0..n {
        let sy = s * y[j];
        for i in 0..n {
            m[(i, j)] += sy * x[i];
        }
    }
}

/// A peak's maximiser moving with the pose: `kk += f C G⁻¹ Cᵀ` over the axes `free` to move
/// (C's rows `c`, G = [g_uu, g_uv, g_vv] = `gss`, where concave; f its share of the normal
/// force).
pub(crate) fn add_maximiser_motion(
    kk: &mut Mat12,
    f: f64,
    c: &[Vec12; 2],
    gss: [f64; 3],
    free: [bool; 2],
    n: usize,
) {
    match free {
        [true, true] => {
            let det = gss[0] * gss[2] - gss[1] * gss[1];
            if gss[0] < 0.0 && det > 0.0 {
                // G⁻¹ = [g22 −g12; −g12 g11] / det
                let (i00, i01, i11) = (gss[2] / det, -gss[1] / det, gss[0] / det);
                outer(kk, f * i00, &c[0], &c[0], n);
                outer(kk, f * i01, &c[0], &c[1], n);
                outer(kk, f * i01, &c[1], &c[0], n);
                outer(kk, f * i11, &c[1], &c[1], n);
            }
        }
        [f0, f1] => {
            for (ax, free) in [(0, f0), (1, f1)] {
                let gaa = gss[2 * ax];
                if free && gaa < 0.0 {
                    outer(kk, f / gaa, &c[ax], &c[ax], n);
                }
            }
        }
    }
}

/// A contact's friction and what its Jacobians need: the friction force `f_fric` at lever
/// `ra` of A (`rb` of B), its slip Jacobian `fric_jac`, and the normal force F_n = `fn_total`
/// with its direction ā, damping slope S = `cstep` and stiffness K e δ^(e−1) = `dfn_dpos`.
pub(crate) struct FrictionTerms<'a> {
    pub levers: [&'a Vec3; 2],
    pub f_fric: &'a Vec3,
    pub fric_jac: &'a Mat3,
    pub abar: &'a Vec12,
    pub cstep: f64,
    pub fn_total: f64,
    pub dfn_dpos: f64,
}

/// Friction's dependence on the normal force F_n (its velocity derivative −S āᵀ, its position
/// derivative −K e δ^(e−1) ā) and on the slip velocity, on the leading `n` rows of the pair
/// of bodies with dofs `da`, `db`.
pub(crate) fn add_friction_jacobians(
    loads: &mut Loads,
    [da, db]: [Option<usize>; 2],
    t: &FrictionTerms,
    n: usize,
) {
    let FrictionTerms {
        levers: [ra, rb],
        f_fric,
        fric_jac,
        abar,
        cstep,
        fn_total,
        dfn_dpos,
    } = *t;
    let mut gc = Vec12::zeros();
    gc.fixed_rows_mut::<6>(0)
        .copy_from(&(point_jt(ra) * f_fric));
    gc.fixed_rows_mut::<6>(6)
        .copy_from(&(-(point_jt(rb) * f_fric)));
    if *f_fric != Vec3::zeros() {
        if cstep != 0.0 {
            let mut df = Mat12::zeros();
            outer(&mut df, -(cstep / fn_total), &gc, abar, n);
            Loads::add_pair(&mut loads.d, [da, db], &df);
        }
        let mut dk = Mat12::zeros();
        outer(&mut dk, -(dfn_dpos / fn_total), &gc, abar, n);
        Loads::add_pair(&mut loads.k, [da, db], &dk);
    }
    loads.damping_pair(da, ra, db, rb, fric_jac);
}

/// One point of contact (an elastic-foundation element, a sphere's centre): the force's
/// direction n and its derivative N = ∂n/∂u with the point's position u relative to B, the
/// signed distance's gradient g (the depth falls along it), levers (world, from A's and B's
/// centres of mass), relative velocity, the normal force's slope dF/dδ, damping coefficient
/// and normal force F.
pub(crate) struct PointElement {
    pub n: Vec3,
    pub h: Mat3,
    pub grad: Vec3,
    pub ra: Vec3,
    pub rb: Vec3,
    pub vrel: Vec3,
    pub kel: f64,
    pub c: f64,
    pub fmag: f64,
}

impl PointElement {
    /// The element's slip: the unit slip direction t, the speed and friction's coefficient and
    /// its slope there, if it slips.
    pub fn slip(&self, fr: &Friction) -> Option<(Vec3, f64, f64, f64)> {
        let n = &self.n;
        let vt = self.vrel - n * n.dot(&self.vrel);
        let s = vt.norm();
        (s >= 1e-15).then(|| {
            let (mu, dmu) = fr.mu(s);
            (vt / s, s, mu, dmu)
        })
    }

    /// The normal force alone through the pair writers of [`Loads`]: `f = F n` with
    /// `∂f/∂u = −K n gᵀ + F N` (u = the element centre relative to B, g the distance's
    /// gradient, N the normal's derivative) and the damping `−c n gᵀ`.
    pub fn add_normal(&self, loads: &mut Loads, da: Option<usize>, db: Option<usize>) {
        let (ra, rb, n) = (&self.ra, &self.rb, &self.n);
        let f = self.fmag * n;
        let kx = -self.kel * n * self.grad.transpose() + self.fmag * self.h;
        loads.contact_pair(da, ra, db, rb, &f, &kx);
        if loads.want_jacobian && self.c != 0.0 {
            let cx = -self.c * n * self.grad.transpose();
            loads.damping_pair(da, ra, db, rb, &cx);
        }
    }

    /// Friction alone, at this element's point (levers and relative velocity: the contact
    /// point's, which may differ from where the normal force was applied), with its slip
    /// Jacobian and its dependence on F_n (`kel`, `c` and `grad` those of the normal force).
    pub fn add_friction(
        &self,
        fr: &Friction,
        loads: &mut Loads,
        da: Option<usize>,
        db: Option<usize>,
    ) {
        let (ra, rb) = (&self.ra, &self.rb);
        let (ft, kf, cx) = self.friction_terms(fr);
        loads.force_q(da, ra, &ft);
        loads.force_q(db, rb, &(-ft));
        if !loads.want_jacobian {
            return;
        }
        if let Some(kf) = kf {
            loads.stiffness_pair(da, ra, db, rb, &kf);
        }
        if cx != Mat3::zeros() {
            loads.damping_pair(da, ra, db, rb, &cx);
        }
    }

    /// Friction's force F_t at this element, its stiffness through F_n, (F_t/F_n)(−K gᵀ) (none
    /// without a friction force), and its damping: the slip Jacobian and F_n's own velocity
    /// dependence, −(c/F_n) F_t gᵀ.
    fn friction_terms(&self, fr: &Friction) -> (Vec3, Option<Mat3>, Mat3) {
        let n = &self.n;
        let pt = Mat3::identity() - n * n.transpose();
        let (ft, jac) = fr.force(self.fmag, &(pt * self.vrel));
        let kf =
            (ft != Vec3::zeros()).then(|| -(self.kel / self.fmag) * ft * self.grad.transpose());
        let cx = jac * pt - (self.c / self.fmag) * ft * self.grad.transpose();
        (ft, kf, cx)
    }
}

/// The sums many points of contact between the same two bodies share (their pair blocks, their
/// forces' turning), added once after the points ([`PointElement::add_to_pair_summed`]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct PairTerms {
    pub k: PairSums,
    pub d: PairSums,
    pub turn: TurnSums,
}

impl PairTerms {
    /// Adds the sums to the loads' K and D (A's dofs `da`, B's `db`, `d = r_b − r_a`).
    pub fn apply(&self, loads: &mut Loads, da: Option<usize>, db: Option<usize>, d: &Vec3) {
        self.k.apply(&mut loads.k, da, db, d);
        self.turn.apply(&mut loads.k, da, db, d);
        self.d.apply(&mut loads.d, da, db, d);
    }
}

impl PointElement {
    /// The normal force ([`PointElement::add_normal`]) and friction
    /// ([`PointElement::add_friction`]) together, the Jacobian's terms summed into `sums` rather
    /// than written per point (the forces are added to Q at once).
    pub fn add_to_pair_summed(
        &self,
        friction: Option<&Friction>,
        loads: &mut Loads,
        (da, db): (Option<usize>, Option<usize>),
        sums: &mut PairTerms,
    ) {
        let (ra, rb, n) = (&self.ra, &self.rb, &self.n);
        let f = self.fmag * n;
        loads.force_q(da, ra, &f);
        loads.force_q(db, rb, &(-f));
        if loads.want_jacobian {
            let kx = -self.kel * n * self.grad.transpose() + self.fmag * self.h;
            sums.k.add(ra, &kx);
            sums.turn.add(ra, &f);
        }
        let Some(fr) = friction else {
            // the damping's −c n gᵀ, as `add_normal` has it
            if loads.want_jacobian && self.c != 0.0 {
                sums.d.add(ra, &(-self.c * n * self.grad.transpose()));
            }
            return;
        };
        let (ft, kf, fric_jac) = self.friction_terms(fr);
        loads.force_q(da, ra, &ft);
        loads.force_q(db, rb, &(-ft));
        if !loads.want_jacobian {
            return;
        }
        if let Some(kf) = kf {
            sums.k.add(ra, &kf);
        }
        let cx = -self.c * n * self.grad.transpose() + fric_jac;
        sums.d.add(ra, &cx);
    }
}
