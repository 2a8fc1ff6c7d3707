//! Hertz-type compliant contact (ADAMS IMPACT; Hunt & Crossley 1975) between a surface on
//! body A (the softer part: an insert half), sampled as a [`HeightGrid`], and a target body B
//! (a closed mesh or an analytic shape).
//!
//! **Penetration.** Each grid node p_i of A penetrates B by g_i = −sd_B(p_i). Between the
//! nodes the depth is the C² cubic-spline approximation ĝ(s) = Σ B_i(s) g_i over the grid
//! position s ([`HeightGrid`]: exact for cubic depth fields), and a local maximum of it is a
//! penetration peak,
//!
//! ```text
//!     δ_k = ĝ(s_k),  ∇_s ĝ(s_k) = 0,     contact point x_k = Σ B_i(s_k) p_i
//! ```
//!
//! — the thesis's "largest penetration, at the centroid of the interpenetration" (§2.3.1),
//! without sampling finely: on a 1 mm grid the force stays within 1 % of K δ^e even for the
//! TKA pair's sharpest radius at a 10 µm penetration (tests/hertz_contact.rs). Peaks are found by a projected Newton ascent on ĝ, seeded
//! at the discrete maxima of the nodes deeper than −20 µm and within 40τ of the deepest
//! (exact candidate lists, [`SampleSearch`]), warm-started from the last evaluation's peaks.
//! A tilted insert can hold two peaks (a condyle on its dish and on its rim); the contact's
//! penetration is their smooth maximum (physics.md), τ = 0.5 µm,
//!
//! ```text
//!     δ = τ ln(1 + Σ_k (exp(δ_k/τ) − 1)),      w_k = ∂δ/∂δ_k
//! ```
//!
//! equal to δ_1 for one peak. δ is C¹ in the poses (the envelope theorem:
//! ∂δ_k/∂q = Σ B_i(s_k) ∂g_i/∂q).
//!
//! **Forces.** The elastic force derives from the potential `U = K δ^(e+1)/(e+1)` (conservative,
//! symmetric Jacobian): forces `F w_k B_i(s_k) n_i` at the nodes, n_i the target's outward
//! normal.
//! Damping and the normal force (thesis eq. 5):
//!
//! ```text
//!     F = max(0, K δ^e + STEP(δ, 0, 0, δ_max, C_max) · δ̇),     δ̇ = Σ_k w_k Σ_i B_i δ̇_i
//! ```
//!
//! Its stiffness: `−K e δ^(e−1) ā āᵀ − F ∇²δ` with a_k = Σ_i B_i(s_k) a_i (a_i = ∂g_i/∂q),
//! ā = Σ w_k a_k and
//!
//! ```text
//!     ∇²δ = Σ_k w_k (Σ_i B_i ∇²g_i − C_kᵀ G_k⁻¹ C_k) + (Σ_k w_k a_k a_kᵀ − ā āᵀ)/τ,
//! ```
//!
//! where `C_k = Σ_i ∇_s B_i a_iᵀ` and `G_k = Σ_i ∇²_s B_i g_i` (the motion of s_k with the pose,
//! over the axes not held at the grid's border). Friction ([`super::friction`]) acts at
//! x = Σ w_k x_k against the tangential slip there.

use super::friction::Friction;
use super::{Category, ContactPair, EvalContext, ForceElement};
use crate::geometry::height_grid::{HeightGrid, WIDTH};
use crate::geometry::search::{SampleSearch, SampleTarget};
use crate::geometry::target::Target;
use crate::math::{step, Mat3, Vec3};
use crate::mech::loads::{Mat12, PointSum, Vec12};
use crate::mech::{BodyId, BodyState, Loads, Scratch};
use smallvec::SmallVec;

mod peaks;

use super::contact_terms::{add_friction_jacobians, add_maximiser_motion, outer, FrictionTerms};
use peaks::{PeakState, Peaks, TAU};

/// The peaks of one evaluation: one or two almost always (a condyle on its dish, and on its
/// rim under a tilted insert), kept off the heap.
/// A window node's part of a contact against a moving target: its weight (peak weight ×
/// interpolation weight), lever arms, normal and curvature (world).
struct NodeTerm {
    w: f64,
    ra: Vec3,
    rb: Vec3,
    n: Vec3,
    h: Mat3,
}

/// A peak's part: its weight, a_k = Σ B_i Ĵ_i n_i, the rows C_k of its maximiser's motion,
/// the interpolated depth's Hessian (u u, u v, v v) and its free axes.
struct PeakTerm {
    w: f64,
    a: Vec12,
    c: [Vec12; 2],
    gss: [f64; 3],
    free: [bool; 2],
}

/// The sums [`HertzContact::gather`] makes over the peaks' window nodes.
struct Gathered {
    /// Against a moving target: each node's terms.
    nodes: Vec<NodeTerm>,
    /// Against a fixed target: the nodes' force and stiffness summed per unit normal force.
    unit_sum: PointSum,
    per_peak: SmallVec<[PeakTerm; 2]>,
    /// ā = Σ w_k a_k.
    abar: Vec12,
    /// The contact point (world).
    xc: Vec3,
    /// Σ w_k B_i n_i (unnormalised mean normal).
    nsum: Vec3,
}

impl HertzParams {
    /// The normal force of penetration δ (m) whose rate is δ̇ = −a · (v_A, ω_A, v_B, ω_B)
    /// (`a` its generalised direction): F = max(0, K δ^e + S δ̇) with the damping slope
    /// S = STEP(δ, 0, 0, δ_max, C_max) (0 without damping); the potential K δ^(e+1)/(e+1) is
    /// added to `loads`. Returns (F, S).
    #[inline]
    pub(crate) fn normal_force(
        &self,
        ctx: &EvalContext,
        (sa, sb): (&BodyState, &BodyState),
        a: &Vec12,
        delta: f64,
        loads: &mut Loads,
    ) -> (f64, f64) {
        let HertzParams { k, e, c_max, d_max } = *self;
        let ddot = if ctx.damping {
            let vel = Vec12::from_column_slice(&[
                sa.v.x, sa.v.y, sa.v.z, sa.w.x, sa.w.y, sa.w.z, sb.v.x, sb.v.y, sb.v.z, sb.w.x,
                sb.w.y, sb.w.z,
            ]);
            -a.dot(&vel)
        } else {
            0.0
        };
        let kde = k * delta.powf(e);
        let (cstep, _) = if ctx.damping {
            step(delta, 0.0, 0.0, d_max, c_max)
        } else {
            (0.0, 0.0)
        };
        let fn_total = (kde + cstep * ddot).max(0.0);
        loads.energy += k * delta.powf(e + 1.0) / (e + 1.0);
        (fn_total, cstep)
    }
}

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
}

/// A sampled-surface ↔ target contact.
#[derive(Debug)]
pub struct HertzContact {
    /// Name (e.g. `medial_contact`).
    pub name: String,
    /// Body carrying the sampled surface (A).
    pub body_a: BodyId,
    /// The sampled surface, COM-relative coordinates of A (m).
    pub grid: HeightGrid,
    /// Target body (B).
    pub body_b: BodyId,
    /// Target geometry in B's geometry frame.
    pub target: Target,
    /// B's centre of mass in its geometry frame (m): target point = local + this.
    pub target_com: Vec3,
    /// Contact law.
    pub params: HertzParams,
    /// Friction, if any.
    pub friction: Option<Friction>,
    /// Candidate search over the grid's nodes.
    search: SampleSearch,
}

impl HertzContact {
    /// Creates the contact. `search`: a prepared candidate search over the grid's nodes — one
    /// [`HertzContact::search_for`] built for the same grid, moved rigidly with it
    /// ([`SampleSearch::moved`]) if the grid was (the model caches one per insert surface);
    /// `None` builds it from the grid.
    pub fn new(
        pair: ContactPair,
        grid: HeightGrid,
        search: Option<SampleSearch>,
        target: Target,
        target_com: Vec3,
        params: HertzParams,
        friction: Option<Friction>,
    ) -> HertzContact {
        let ContactPair {
            name,
            body_a,
            body_b,
        } = pair;
        let search = search.unwrap_or_else(|| Self::search_for(&grid));
        HertzContact {
            name,
            body_a,
            grid,
            body_b,
            target,
            target_com,
            params,
            friction,
            search,
        }
    }

    /// The grid's nodes and the target they are measured against.
    fn sample_target(&self) -> SampleTarget<'_> {
        SampleTarget {
            samples: &self.grid.points,
            target: &self.target,
            com: &self.target_com,
        }
    }

    /// The candidate search over a grid's nodes: lists refreshed by flood fill across the
    /// grid.
    pub fn search_for(grid: &HeightGrid) -> SampleSearch {
        let nb: Vec<Vec<u32>> = (0..grid.points.len())
            .map(|k| {
                let (i, j) = ((k / grid.nv) as i64, (k % grid.nv) as i64);
                [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)]
                    .iter()
                    .map(|(di, dj)| (i + di, j + dj))
                    .filter(|&(a, b)| a >= 0 && b >= 0 && a < grid.nu as i64 && b < grid.nv as i64)
                    .map(|(a, b)| (a as usize * grid.nv + b as usize) as u32)
                    .collect()
            })
            .collect();
        // skin 50 µm: the insert slides ≈ 0.4 mm per degree under the condyle, so the list is
        // rebuilt about once per angle whatever the skin, and a thin one lists fewer nodes
        // (a TKA flexion: 4 % fewer instructions than 0.1 mm; 30 µm rebuilds within an angle)
        SampleSearch::new(&grid.points, 0.05e-3, true).with_neighbours(nb)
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

impl HertzContact {
    /// The sums over each peak's window nodes (interpolation weights × peak weights `wk`):
    /// the nodes' force terms, ā and each peak's a_k and C_k rows, the contact point and the
    /// mean normal (`jac`: whether the Jacobian's rows are wanted).
    fn gather(
        &self,
        ctx: &EvalContext,
        st: &PeakState,
        peaks: &Peaks,
        wk: &[f64],
        jac: bool,
    ) -> Gathered {
        let sa = &ctx.states[self.body_a];
        let sb = &ctx.states[self.body_b];
        let db = ctx.bodies[self.body_b].dof;
        let rbm = sb.world_from_body.r;
        // B's frame is often the world's (a fixed femur): then nothing needs turning
        let turned = rbm != Mat3::identity();
        // B's levers matter when B has degrees of freedom or turns (the damping's velocity)
        let b_levers = db.is_some() || sb.w != Vec3::zeros();
        let mut nodes: Vec<NodeTerm> = Vec::new();
        let mut unit_sum = PointSum::default();
        let mut per_peak: SmallVec<[PeakTerm; 2]> = SmallVec::new();
        let mut abar = Vec12::zeros();
        let mut xc = Vec3::zeros();
        let mut nsum = Vec3::zeros();
        for (peak, &w_k) in peaks.iter().zip(wk) {
            let mut pp = PeakTerm {
                w: w_k,
                a: Vec12::zeros(),
                c: [Vec12::zeros(); 2],
                gss: [0.0; 3],
                free: peak.free,
            };
            // Σ c_i n_i, Σ c_i r_ai × n_i, Σ c_i r_bi × n_i for c = B_i, ∂_u B_i, ∂_v B_i: the
            // rows of a_k and C_k (B's lever only when B moves)
            let (mut sn, mut sta, mut stb) =
                ([Vec3::zeros(); 3], [Vec3::zeros(); 3], [Vec3::zeros(); 3]);
            for a in 0..WIDTH {
                for b in 0..WIDTH {
                    let idx = self
                        .grid
                        .index(peak.stencil.first[0] + a, peak.stencil.first[1] + b);
                    let depth = &st.memo[idx];
                    let (w, dw, hw) = peak.stencil.weight(a, b);
                    let ra = sa.world_from_body.r * self.grid.points[idx];
                    let x = sa.world_from_body.p + ra;
                    xc += w_k * w * x;
                    let Some(d) = depth else { continue };
                    pp.gss = [
                        pp.gss[0] + hw[0] * d.g,
                        pp.gss[1] + hw[1] * d.g,
                        pp.gss[2] + hw[2] * d.g,
                    ];
                    let rb = x - sb.world_from_body.p;
                    let n = if turned { rbm * d.n } else { d.n };
                    let ta = ra.cross(&n);
                    // the rows of C_k (∂_u B_i, ∂_v B_i) serve the Jacobian only
                    let rows = if jac { 3 } else { 1 };
                    for (m, c) in [w, dw[0], dw[1]].into_iter().enumerate().take(rows) {
                        sn[m] += c * n;
                        sta[m] += c * ta;
                    }
                    if b_levers {
                        let tb = rb.cross(&n);
                        for (m, c) in [w, dw[0], dw[1]].into_iter().enumerate().take(rows) {
                            stb[m] += c * tb;
                        }
                    }
                    nsum += w_k * w * n;
                    if db.is_none() {
                        // against a fixed target: sum the nodes at once, per unit F_n (their
                        // curvature stiffness only when the Jacobian is wanted)
                        if w != 0.0 {
                            if jac {
                                let h = if turned {
                                    rbm * d.h * rbm.transpose()
                                } else {
                                    d.h
                                };
                                unit_sum.add(&ra, &(w_k * w * n), &((w_k * w) * h));
                            } else {
                                unit_sum.add_force(&ra, &(w_k * w * n));
                            }
                        }
                    } else {
                        let h = if turned {
                            rbm * d.h * rbm.transpose()
                        } else {
                            d.h
                        };
                        nodes.push(NodeTerm {
                            w: w_k * w,
                            ra,
                            rb,
                            n,
                            h,
                        });
                    }
                }
            }
            let row = |m: usize| {
                Vec12::from_column_slice(&[
                    sn[m].x, sn[m].y, sn[m].z, sta[m].x, sta[m].y, sta[m].z, -sn[m].x, -sn[m].y,
                    -sn[m].z, -stb[m].x, -stb[m].y, -stb[m].z,
                ])
            };
            pp.a = row(0);
            pp.c = [row(1), row(2)];
            abar += w_k * pp.a;
            per_peak.push(pp);
        }
        Gathered {
            nodes,
            unit_sum,
            per_peak,
            abar,
            xc,
            nsum,
        }
    }
}

impl ForceElement for HertzContact {
    fn detached(&self, bodies: &[crate::mech::Body]) -> bool {
        crate::force::without_dofs(bodies, self.body_b)
    }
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
    fn clearance(&self, ctx: &EvalContext, scratch: &mut Scratch, below: f64) -> Option<f64> {
        let rel = ctx.b_from_a(self.body_b, self.body_a);
        let st = scratch.get::<PeakState>();
        let peaks = self.peaks(&rel, st);
        Some(
            match peaks
                .iter()
                .map(|p| p.delta)
                .fold(f64::NEG_INFINITY, f64::max)
            {
                d if d.is_finite() => -d,
                // no node within MARGIN: the nodes' nearest approach (known if the search has just
                // rebuilt its list here)
                _ => self.search.nearest_at(&st.search, &rel).unwrap_or_else(|| {
                    self.search
                        .clearance(&mut st.search, &self.sample_target(), &rel, below)
                }),
            },
        )
    }

    fn eval(&self, ctx: &EvalContext, scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        out.fill(0.0);
        let sa = &ctx.states[self.body_a];
        let sb = &ctx.states[self.body_b];
        let (da, db) = (ctx.bodies[self.body_a].dof, ctx.bodies[self.body_b].dof);
        let rel = ctx.b_from_a(self.body_b, self.body_a);
        let st = scratch.get::<PeakState>();
        let mut peaks = self.peaks(&rel, st);
        peaks.retain(|p| p.delta > 0.0);
        if peaks.is_empty() {
            return;
        }
        // smooth maximum over the peaks, shifted for range
        let m = peaks.iter().map(|p| p.delta).fold(0.0, f64::max);
        let base = (-m / TAU).exp();
        let ex: SmallVec<[f64; 2]> = peaks.iter().map(|p| ((p.delta - m) / TAU).exp()).collect();
        let denom = base + ex.iter().map(|x| x - base).sum::<f64>();
        let delta = m + TAU * denom.ln();
        let wk: SmallVec<[f64; 2]> = ex.iter().map(|x| x / denom).collect();
        let HertzParams { k, e, .. } = self.params;
        let Gathered {
            nodes,
            unit_sum,
            per_peak,
            abar,
            xc,
            nsum,
        } = self.gather(ctx, st, &peaks, &wk, loads.want_jacobian);
        // δ̇ = Σ_k w_k Σ_i B_i (−n_i · (v_A(x_i) − v_B(x_i))) = −ā · (v_A, ω_A, v_B, ω_B), as
        // n · (ω × r) = ω · (r × n)
        let (fn_total, cstep) = self.params.normal_force(ctx, (sa, sb), &abar, delta, loads);
        // node forces F w_k B_i n_i, with the nodes' curvature stiffness F w_k B_i H_i (H_i the
        // signed distance's Hessian), the field's rotation with B and B's lever (see
        // `Loads::contact_pair`)
        if db.is_none() {
            unit_sum.scaled(fn_total).apply(loads, da);
        } else {
            for nd in nodes.iter().filter(|nd| nd.w != 0.0) {
                let f = fn_total * nd.w * nd.n;
                loads.contact_pair(da, &nd.ra, db, &nd.rb, &f, &((fn_total * nd.w) * nd.h));
            }
        }
        let nbar = nsum.normalize();
        // friction at the contact point
        let mut f_fric = Vec3::zeros();
        let mut fric_jac = Mat3::zeros();
        let (rca, rcb) = (xc - sa.world_from_body.p, xc - sb.world_from_body.p);
        if let Some(fr) = &self.friction.map(|f| {
            if ctx.stiction {
                f
            } else {
                f.without_stiction()
            }
        }) {
            let vrel = sa.point_velocity(&rca) - sb.point_velocity(&rcb);
            let pt = Mat3::identity() - nbar * nbar.transpose();
            let vt = pt * vrel;
            let (ft, jac) = fr.force(fn_total, &vt);
            f_fric = ft;
            fric_jac = jac * pt;
            loads.force_q(da, &rca, &ft);
            loads.force_q(db, &rcb, &(-ft));
        }
        let xc_a = sa.world_from_body.inverse_apply(&xc);
        out[0] = fn_total;
        out[1] = delta * 1e3;
        out[2] = xc_a.x * 1e3;
        out[3] = xc_a.y * 1e3;
        out[4] = xc_a.z * 1e3;
        out[5] = f_fric.norm();
        let n_a = sa.world_from_body.r.transpose() * nbar;
        out[6] = n_a.x;
        out[7] = n_a.y;
        out[8] = n_a.z;
        if !loads.want_jacobian || fn_total <= 0.0 {
            return;
        }
        // stiffness beyond the nodes' own: −K e δ^(e−1) ā āᵀ, each peak's maximiser moving
        // with the pose, F w_k C_kᵀ G_k⁻¹ C_k, and the smooth maximum's spread,
        // −(F/τ)(Σ w_k a_k a_kᵀ − ā āᵀ) (F = F_n; the damping term's position derivative is
        // neglected, see `force`)
        // against a fixed target only B's half of the 12 rows is used: outer products on the
        // first 6 (`n`)
        let n = if db.is_some() { 12 } else { 6 };
        let mut kk = Mat12::zeros();
        outer(&mut kk, -(k * e * delta.powf(e - 1.0)), &abar, &abar, n);
        let mut spread = Mat12::zeros();
        if per_peak.len() > 1 {
            outer(&mut spread, -1.0, &abar, &abar, n);
        }
        for pp in &per_peak {
            let (c, gss, f) = (&pp.c, pp.gss, fn_total * pp.w);
            if per_peak.len() > 1 {
                outer(&mut spread, pp.w, &pp.a, &pp.a, n);
            }
            add_maximiser_motion(&mut kk, f, c, gss, pp.free, n);
        }
        if per_peak.len() > 1 {
            kk -= (fn_total / TAU) * spread;
        }
        Loads::add_pair(&mut loads.k, [da, db], &kk);
        // damping: D = −S ā āᵀ
        if cstep != 0.0 {
            let mut dd = Mat12::zeros();
            outer(&mut dd, -cstep, &abar, &abar, n);
            Loads::add_pair(&mut loads.d, [da, db], &dd);
        }
        if self.friction.is_some() {
            // the friction force scales with F_n
            let terms = FrictionTerms {
                levers: [&rca, &rcb],
                f_fric: &f_fric,
                fric_jac: &fric_jac,
                abar: &abar,
                cstep,
                fn_total,
                dfn_dpos: k * e * delta.powf(e - 1.0),
            };
            add_friction_jacobians(loads, [da, db], &terms, n);
        }
    }
}
