//! The load accumulator: generalised forces `Q`, their position Jacobian `K = ∂Q/∂Δ`, their
//! velocity Jacobian `D = ∂Q/∂(v, ω)` and the potential energy, gathered from every force
//! element in one place.
//!
//! A point force `f` at world lever `r` on a body maps to `Q = Jᵀ f` with the point Jacobian
//! `J = [I, −[r]×]` (`δx = δp + δθ × r`). Moving the lever adds the geometric stiffness
//! `∂τ/∂δθ = [f]× [r]×` (because `(δθ × r) × f = [f]×[r]× δθ`).

use crate::math::{skew, Mat3, Vec3};
use nalgebra::{DMatrix, DVector, SMatrix, SVector};

/// 12-vector over two bodies' degrees of freedom.
pub type Vec12 = SVector<f64, 12>;
/// 12×12 block over two bodies.
pub type Mat12 = SMatrix<f64, 12, 12>;
/// 12×3 map of a point force at a contact between two bodies.
pub type Mat12x3 = SMatrix<f64, 12, 3>;

/// Accumulated generalised loads of a system evaluation.
#[derive(Debug, Clone)]
pub struct Loads {
    /// Generalised forces (N, N·m), 6 per free body.
    pub q: DVector<f64>,
    /// `∂Q/∂Δ` (N/m, N, N·m/rad …).
    pub k: DMatrix<f64>,
    /// `∂Q/∂(v, ω)` (N·s/m …).
    pub d: DMatrix<f64>,
    /// Potential energy of the conservative elements (J).
    pub energy: f64,
    /// Whether Jacobians are wanted (skipped otherwise).
    pub want_jacobian: bool,
    /// The auxiliary ODE states' rates ż (their units per second), when the loads carry the
    /// system's auxiliary states ([`Loads::with_aux`]; empty otherwise).
    pub aux_rate: DVector<f64>,
    /// `∂Q/∂z` (dofs × auxiliary states).
    pub q_z: DMatrix<f64>,
    /// `∂ż/∂Δ` (auxiliary states × dofs).
    pub aux_q: DMatrix<f64>,
    /// `∂ż/∂(v, ω)` (auxiliary states × dofs).
    pub aux_v: DMatrix<f64>,
    /// `∂ż/∂z` (auxiliary states × auxiliary states).
    pub aux_z: DMatrix<f64>,
}

/// The point-Jacobian transpose `Jᵀ = [I; [r]×]` (6×3) for lever `r`.
#[inline]
pub fn point_jt(r: &Vec3) -> SMatrix<f64, 6, 3> {
    let mut m = SMatrix::<f64, 6, 3>::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&Mat3::identity());
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&skew(r));
    m
}

impl Loads {
    /// Zeroed loads for `n` degrees of freedom.
    pub fn new(n: usize, want_jacobian: bool) -> Loads {
        Loads {
            q: DVector::zeros(n),
            k: if want_jacobian {
                DMatrix::zeros(n, n)
            } else {
                DMatrix::zeros(0, 0)
            },
            d: if want_jacobian {
                DMatrix::zeros(n, n)
            } else {
                DMatrix::zeros(0, 0)
            },
            energy: 0.0,
            want_jacobian,
            aux_rate: DVector::zeros(0),
            q_z: DMatrix::zeros(0, 0),
            aux_q: DMatrix::zeros(0, 0),
            aux_v: DMatrix::zeros(0, 0),
            aux_z: DMatrix::zeros(0, 0),
        }
    }

    /// As [`Loads::new`], with room for `naux` auxiliary states' rates (and their Jacobian
    /// blocks, if wanted).
    pub fn with_aux(n: usize, naux: usize, want_jacobian: bool) -> Loads {
        let mut l = Loads::new(n, want_jacobian);
        l.aux_rate = DVector::zeros(naux);
        if want_jacobian {
            l.q_z = DMatrix::zeros(n, naux);
            l.aux_q = DMatrix::zeros(naux, n);
            l.aux_v = DMatrix::zeros(naux, n);
            l.aux_z = DMatrix::zeros(naux, naux);
        }
        l
    }

    /// Whether the loads carry auxiliary states up to index `end` (exclusive), with their
    /// Jacobian blocks if `jacobian`.
    pub fn has_aux(&self, end: usize, jacobian: bool) -> bool {
        self.aux_rate.len() >= end && (!jacobian || self.aux_z.nrows() >= end)
    }

    /// Resets to zero, keeping the allocation.
    pub fn clear(&mut self) {
        // as slices: a memset, where nalgebra's element iterator is not vectorised
        self.q.as_mut_slice().fill(0.0);
        self.k.as_mut_slice().fill(0.0);
        self.d.as_mut_slice().fill(0.0);
        self.energy = 0.0;
        self.aux_rate.as_mut_slice().fill(0.0);
        self.q_z.as_mut_slice().fill(0.0);
        self.aux_q.as_mut_slice().fill(0.0);
        self.aux_v.as_mut_slice().fill(0.0);
        self.aux_z.as_mut_slice().fill(0.0);
    }

    /// Adds `other`'s generalised forces, energy and (when wanted) Jacobians: the loads of
    /// one element evaluated on its own ([`super::split`]; its auxiliary blocks are empty).
    pub fn add_from(&mut self, other: &Loads) {
        for (a, b) in self.q.as_mut_slice().iter_mut().zip(other.q.as_slice()) {
            *a += b;
        }
        self.energy += other.energy;
        if self.want_jacobian {
            for (a, b) in self.k.as_mut_slice().iter_mut().zip(other.k.as_slice()) {
                *a += b;
            }
            for (a, b) in self.d.as_mut_slice().iter_mut().zip(other.d.as_slice()) {
                *a += b;
            }
        }
    }

    /// Adds a force `f` at world lever `r` on the body with dof offset `dof` (nothing for a
    /// fixed or prescribed body), including the lever's geometric stiffness.
    #[inline]
    pub fn force_at(&mut self, dof: Option<usize>, r: &Vec3, f: &Vec3) {
        let Some(o) = dof else { return };
        let t = r.cross(f);
        for i in 0..3 {
            self.q[o + i] += f[i];
            self.q[o + 3 + i] += t[i];
        }
        if self.want_jacobian {
            let g = skew(f) * skew(r);
            add3(&mut self.k, o + 3, o + 3, &g);
        }
    }

    /// Adds a net force and torque (about the centre of mass) with no Jacobian terms.
    #[inline]
    pub fn wrench(&mut self, dof: Option<usize>, f: &Vec3, t: &Vec3) {
        let Some(o) = dof else { return };
        for i in 0..3 {
            self.q[o + i] += f[i];
            self.q[o + 3 + i] += t[i];
        }
    }

    /// Adds a force without any Jacobian term (for forces whose position derivative is
    /// neglected, such as friction): `f` at lever `r`.
    #[inline]
    pub fn force_q(&mut self, dof: Option<usize>, r: &Vec3, f: &Vec3) {
        self.wrench(dof, f, &r.cross(f));
    }

    /// A contact force `f` at a material point x of body A (lever `ra`) and `−f` on body B at
    /// the same place (lever `rb = x − p_B`), where `f` depends on x's position relative to
    /// B, `u`, with `kx = ∂f/∂u`, and turns with B (a field attached to B). Adds Q and
    ///
    /// ```text
    ///   ∂f = kx (J_a Δ_A − J_b Δ_B) − [f]× δθ_B
    ///   ∂τ_B (lever) = [f]× (J_a Δ_A − δp_B)        (x moves with A, not with B)
    /// ```
    #[inline]
    pub fn contact_pair(
        &mut self,
        da: Option<usize>,
        ra: &Vec3,
        db: Option<usize>,
        rb: &Vec3,
        f: &Vec3,
        kx: &Mat3,
    ) {
        self.force_at(da, ra, f);
        self.force_q(db, rb, &(-f));
        if !self.want_jacobian {
            return;
        }
        let fx = skew(f);
        self.stiffness_pair(da, ra, db, rb, kx);
        self.stiffness_prot(da, ra, db, &(-fx));
        self.stiffness_prot(db, rb, db, &fx);
        self.lever_on_b(da, ra, db, &fx);
    }

    /// B's torque lever for a reaction applied at a material point of A (lever `ra`):
    /// `∂τ_B = [f]× (J_a Δ_A − δp_B)`, with `fx = [f]×` of the force on A.
    #[inline]
    pub fn lever_on_b(&mut self, da: Option<usize>, ra: &Vec3, db: Option<usize>, fx: &Mat3) {
        if let Some(b) = db {
            if let Some(a) = da {
                add3(&mut self.k, b + 3, a, fx);
                add3(&mut self.k, b + 3, a + 3, &(-(fx * skew(ra))));
            }
            add3(&mut self.k, b + 3, b, &(-fx));
        }
    }

    /// Adds a torque (about the centre of mass) to a body.
    #[inline]
    pub fn torque(&mut self, dof: Option<usize>, t: &Vec3) {
        let Some(o) = dof else { return };
        for i in 0..3 {
            self.q[o + 3 + i] += t[i];
        }
    }

    /// `K[i, j] += J_iᵀ kx J_j` where `kx = ∂f_i/∂x_j` relates the force at point `i`
    /// (lever `ri`) to the displacement of point `j` (lever `rj`).
    #[inline]
    pub fn stiffness_pp(
        &mut self,
        di: Option<usize>,
        ri: &Vec3,
        dj: Option<usize>,
        rj: &Vec3,
        kx: &Mat3,
    ) {
        if let (Some(i), Some(j)) = (di, dj) {
            pp_block(&mut self.k, i, ri, j, rj, kx);
        }
    }

    /// The stiffness of an action–reaction pair: a force f on A at lever `ra` and −f on B at
    /// `rb`, with `kx = ∂f/∂(x_a − x_b)` — `stiffness_pp` with `kx` on the diagonal blocks and
    /// `−kx` off them.
    #[inline]
    pub fn stiffness_pair(
        &mut self,
        da: Option<usize>,
        ra: &Vec3,
        db: Option<usize>,
        rb: &Vec3,
        kx: &Mat3,
    ) {
        self.pair(Loads::stiffness_pp, da, ra, db, rb, kx);
    }

    /// As [`Loads::stiffness_pair`] for the damping, `cx = ∂f/∂(v_a − v_b)`.
    #[inline]
    pub fn damping_pair(
        &mut self,
        da: Option<usize>,
        ra: &Vec3,
        db: Option<usize>,
        rb: &Vec3,
        cx: &Mat3,
    ) {
        self.pair(Loads::damping_pp, da, ra, db, rb, cx);
    }

    /// The four blocks of an action–reaction pair through a point-point block writer: `x` on
    /// the diagonal, `−x` off it.
    #[inline]
    fn pair(
        &mut self,
        block: fn(&mut Loads, Option<usize>, &Vec3, Option<usize>, &Vec3, &Mat3),
        da: Option<usize>,
        ra: &Vec3,
        db: Option<usize>,
        rb: &Vec3,
        x: &Mat3,
    ) {
        let minus = -x;
        block(self, da, ra, da, ra, x);
        block(self, da, ra, db, rb, &minus);
        block(self, db, rb, da, ra, &minus);
        block(self, db, rb, db, rb, x);
    }

    /// `D[i, j] += J_iᵀ cx J_j` with `cx = ∂f_i/∂v_j` (point velocities).
    #[inline]
    pub fn damping_pp(
        &mut self,
        di: Option<usize>,
        ri: &Vec3,
        dj: Option<usize>,
        rj: &Vec3,
        cx: &Mat3,
    ) {
        if let (Some(i), Some(j)) = (di, dj) {
            pp_block(&mut self.d, i, ri, j, rj, cx);
        }
    }

    /// `K[i, rot j] += J_iᵀ m` where `m = ∂f_i/∂θ_j` (a force that turns with body j).
    #[inline]
    pub fn stiffness_prot(&mut self, di: Option<usize>, ri: &Vec3, dj: Option<usize>, m: &Mat3) {
        if let (Some(i), Some(j)) = (di, dj) {
            add3(&mut self.k, i, j + 3, m);
            add3(&mut self.k, i + 3, j + 3, &(skew(ri) * m));
        }
    }

    /// `K[rot i, rot j] += m` (torque–rotation coupling).
    #[inline]
    pub fn stiffness_rotrot(&mut self, di: Option<usize>, dj: Option<usize>, m: &Mat3) {
        if let (Some(i), Some(j)) = (di, dj) {
            add3(&mut self.k, i + 3, j + 3, m);
        }
    }

    /// Adds a 12×12 block over two bodies (`K` or `D`).
    pub fn add_pair(target: &mut DMatrix<f64>, dofs: [Option<usize>; 2], m: &Mat12) {
        for (bi, di) in dofs.iter().enumerate() {
            let Some(i) = di else { continue };
            for (bj, dj) in dofs.iter().enumerate() {
                let Some(j) = dj else { continue };
                for r in 0..6 {
                    for c in 0..6 {
                        target[(i + r, j + c)] += m[(bi * 6 + r, bj * 6 + c)];
                    }
                }
            }
        }
    }
}

#[inline]
fn add3(m: &mut DMatrix<f64>, r: usize, c: usize, b: &Mat3) {
    for i in 0..3 {
        for j in 0..3 {
            m[(r + i, c + j)] += b[(i, j)];
        }
    }
}

#[inline]
fn pp_block(m: &mut DMatrix<f64>, i: usize, ri: &Vec3, j: usize, rj: &Vec3, kx: &Mat3) {
    let si = skew(ri);
    let sj = skew(rj);
    let a = kx;
    let b = -(kx * sj);
    add3(m, i, j, a);
    add3(m, i, j + 3, &b);
    add3(m, i + 3, j, &(si * a));
    add3(m, i + 3, j + 3, &(si * b));
}

/// The terms of [`Loads::contact_pair`] that its force's turning and levers give — the
/// force's geometric stiffness on A (`[f]× [r_a]×`), its turning with B (`∓[f]×` at both
/// levers) and B's lever moving with A's point — for many points of contact between the same
/// two bodies, summed: with F₀ = Σ [f]×, F₁ = Σ [r_a]× [f]×, F₂ = Σ [f]× [r_a]× and D = [d]×,
/// d = r_b − r_a, they are K[A_rot, A_rot] += F₂, K[A, B_rot] −= F₀, K[A_rot, B_rot] −= F₁,
/// K[B, B_rot] += F₀, K[B_rot, B_rot] += F₁ + D F₀, K[B_rot, A] += F₀, K[B_rot, A_rot] −= F₂,
/// K[B_rot, B] −= F₀.
#[derive(Debug, Clone, Copy, Default)]
pub struct TurnSums {
    f: [Mat3; 3],
    any: bool,
}

impl TurnSums {
    /// Adds a point of contact's force `force` (on A) at lever `ra` of A.
    #[inline]
    pub fn add(&mut self, ra: &Vec3, force: &Vec3) {
        let (fx, sr) = (skew(force), skew(ra));
        self.f[0] += fx;
        self.f[1] += sr * fx;
        self.f[2] += fx * sr;
        self.any = true;
    }

    /// Adds the terms to `k`, A's dofs at `da`, B's at `db`, with `d = r_b − r_a`.
    pub fn apply(&self, k: &mut DMatrix<f64>, da: Option<usize>, db: Option<usize>, d: &Vec3) {
        if !self.any {
            return;
        }
        let [f0, f1, f2] = self.f;
        if let Some(a) = da {
            add3(k, a + 3, a + 3, &f2);
        }
        if let Some(b) = db {
            if let Some(a) = da {
                add3(k, a, b + 3, &(-f0));
                add3(k, a + 3, b + 3, &(-f1));
                add3(k, b + 3, a, &f0);
                add3(k, b + 3, a + 3, &(-f2));
            }
            add3(k, b, b + 3, &f0);
            add3(k, b + 3, b + 3, &(f1 + skew(d) * f0));
            add3(k, b + 3, b, &(-f0));
        }
    }
}

/// The action–reaction blocks of many points of contact between the same two bodies
/// ([`Loads::stiffness_pair`] or [`Loads::damping_pair`] of each, `x = ∂f/∂(x_a − x_b)`),
/// summed before they are added: every point's levers satisfy r_b = r_a + d with one d
/// (= p_A − p_B), so with S₀ = Σ x, S₁ = Σ [r_a]× x, S₂ = Σ x [r_a]×, S₃ = Σ [r_a]× x [r_a]× and
/// D = [d]× the four 6 × 6 blocks are
///
/// ```text
///   AA = [S₀, −S₂; S₁, −S₃]          AB = [−S₀, S₂ + S₀D; −S₁, S₃ + S₁D]
///   BA = [−S₀, S₂; −(S₁ + DS₀), S₃ + DS₂]
///   BB = [S₀, −(S₂ + S₀D); S₁ + DS₀, −(S₃ + S₁D + DS₂ + DS₀D)]
/// ```
///
/// — four 3 × 3 sums a point instead of four 6 × 6 blocks written into the matrix.
#[derive(Debug, Clone, Copy, Default)]
pub struct PairSums {
    s: [Mat3; 4],
    any: bool,
}

impl PairSums {
    /// Adds a point of contact at lever `ra` of A with `x = ∂f/∂(x_a − x_b)`.
    #[inline]
    pub fn add(&mut self, ra: &Vec3, x: &Mat3) {
        let sr = skew(ra);
        let xs = x * sr;
        self.s[0] += x;
        self.s[1] += sr * x;
        self.s[2] += xs;
        self.s[3] += sr * xs;
        self.any = true;
    }

    /// Adds the sums' four blocks to `m` (`K` or `D`), A's dofs at `da`, B's at `db`, with
    /// `d = r_b − r_a`.
    pub fn apply(&self, m: &mut DMatrix<f64>, da: Option<usize>, db: Option<usize>, d: &Vec3) {
        if !self.any {
            return;
        }
        let [s0, s1, s2, s3] = self.s;
        let dd = skew(d);
        let put = |m: &mut DMatrix<f64>, i: usize, j: usize, b: [Mat3; 4]| {
            add3(m, i, j, &b[0]);
            add3(m, i, j + 3, &b[1]);
            add3(m, i + 3, j, &b[2]);
            add3(m, i + 3, j + 3, &b[3]);
        };
        if let Some(a) = da {
            put(m, a, a, [s0, -s2, s1, -s3]);
        }
        if let (Some(a), Some(b)) = (da, db) {
            put(m, a, b, [-s0, s2 + s0 * dd, -s1, s3 + s1 * dd]);
            put(m, b, a, [-s0, s2, -(s1 + dd * s0), s3 + dd * s2]);
        }
        if let Some(b) = db {
            put(
                m,
                b,
                b,
                [
                    s0,
                    -(s2 + s0 * dd),
                    s1 + dd * s0,
                    -(s3 + s1 * dd + dd * s2 + dd * s0 * dd),
                ],
            );
        }
    }
}

/// Sums rank-one blocks `a (J_rᵀ u)(J_rᵀ v)ᵀ` on one body's own 6 × 6 rows and columns
/// (`J_rᵀ u = [u; r × u]`, [`Block6::lever`]) — a point of the body against a fixed one whose
/// 3 × 3 Jacobian is a sum of outer products `a u vᵀ` (an elastic-foundation element's
/// −K n gᵀ, friction's slip terms) — added once: 36 multiply-adds a term, where the same
/// block by 3 × 3 products costs about five times that.
#[derive(Debug, Clone, Copy, Default)]
pub struct Block6 {
    m: SMatrix<f64, 6, 6>,
    any: bool,
}

impl Block6 {
    /// `J_rᵀ u = [u; r × u]`: the generalised force of a unit force `u` at lever `r`.
    #[inline]
    pub fn lever(u: &Vec3, r: &Vec3) -> SVector<f64, 6> {
        let t = r.cross(u);
        SVector::<f64, 6>::new(u.x, u.y, u.z, t.x, t.y, t.z)
    }

    /// Adds `a u6 v6ᵀ`.
    #[inline]
    pub fn add(&mut self, a: f64, u6: &SVector<f64, 6>, v6: &SVector<f64, 6>) {
        self.m.ger(a, u6, v6, 1.0);
        self.any = true;
    }

    /// Adds the sum to `m` (`Loads::k` or `Loads::d`) on the body with dof offset `dof`.
    pub fn apply(&self, m: &mut DMatrix<f64>, dof: Option<usize>) {
        let (Some(o), true) = (dof, self.any) else {
            return;
        };
        for j in 0..6 {
            for i in 0..6 {
                m[(o + i, o + j)] += self.m[(i, j)];
            }
        }
    }
}

/// Sums many point forces on one body against a fixed (or prescribed) one — the contact
/// nodes of an insert on a fixed femur — so that their loads and stiffness are added once:
/// the same as [`Loads::contact_pair`] per point with no second body, at the cost of a few
/// 3 × 3 sums per point.
#[derive(Debug, Clone, Copy, Default)]
pub struct PointSum {
    f: Vec3,
    t: Vec3,
    /// Σ [f]×[r]× (the levers' geometric stiffness).
    g: Mat3,
    /// Σ kx, Σ kx [r]×, Σ [r]× kx [r]× (Σ [r]× kx is −(Σ kx [r]×)ᵀ for symmetric kx).
    k: Mat3,
    kr: Mat3,
    rkr: Mat3,
    /// Σ ([r]× kx + (kx [r]×)ᵀ) over the points whose kx is not symmetric (zero for the
    /// others): what Σ [r]× kx differs from −(Σ kx [r]×)ᵀ by.
    rk_asym: Mat3,
}

impl PointSum {
    /// Adds a force `f` at lever `r` whose derivative with the point's position is `kx`
    /// (symmetric, as the Hessian of a distance is). The products with \[r\]× are written out:
    /// \[f\]×\[r\]× = r fᵀ − (f·r) I, and \[r\]× kx = −(kx \[r\]×)ᵀ for a symmetric kx.
    #[inline]
    pub fn add(&mut self, r: &Vec3, f: &Vec3, kx: &Mat3) {
        debug_assert!(
            (kx - kx.transpose()).norm() <= 1e-9 * kx.norm().max(1e-300),
            "PointSum::add needs a symmetric kx (add_general takes any)"
        );
        self.add_terms(r, f, kx);
    }

    /// As [`PointSum::add`] for a `kx` that need not be symmetric (a force whose direction is
    /// not its magnitude's gradient): \[r\]× kx is summed as well.
    #[inline]
    pub fn add_general(&mut self, r: &Vec3, f: &Vec3, kx: &Mat3) {
        let ksr = self.add_terms(r, f, kx);
        self.rk_asym += Mat3::from_columns(&[
            r.cross(&kx.column(0).into_owned()),
            r.cross(&kx.column(1).into_owned()),
            r.cross(&kx.column(2).into_owned()),
        ]) + ksr.transpose();
    }

    /// The sums of [`PointSum::add`]; returns kx \[r\]×.
    #[inline]
    fn add_terms(&mut self, r: &Vec3, f: &Vec3, kx: &Mat3) -> Mat3 {
        self.add_lever(r, f);
        // kx [r]×, column by column: (kx [r]×) e_j = kx (r × e_j)... = kx col combinations
        let (k0, k1, k2) = (
            kx.column(0).into_owned(),
            kx.column(1).into_owned(),
            kx.column(2).into_owned(),
        );
        let ksr = Mat3::from_columns(&[
            r.z * k1 - r.y * k2,
            r.x * k2 - r.z * k0,
            r.y * k0 - r.x * k1,
        ]);
        self.k += kx;
        self.kr += ksr;
        // [r]× ksr, column by column: r × (column)
        self.rkr += Mat3::from_columns(&[
            r.cross(&ksr.column(0).into_owned()),
            r.cross(&ksr.column(1).into_owned()),
            r.cross(&ksr.column(2).into_owned()),
        ]);
        ksr
    }

    /// Adds a force `f` at lever `r` with its lever's geometric stiffness but no stiffness of
    /// its own (`kx` = 0; [`PointSum::add`] with the `kx` terms left to another sum).
    #[inline]
    pub fn add_lever(&mut self, r: &Vec3, f: &Vec3) {
        self.f += f;
        self.t += r.cross(f);
        self.g += r * f.transpose() - Mat3::from_diagonal_element(f.dot(r));
    }

    /// Adds a force `f` at lever `r` to the force and torque only (the same sums as
    /// [`PointSum::add`]'s), for an evaluation that wants no Jacobian.
    #[inline]
    pub fn add_force(&mut self, r: &Vec3, f: &Vec3) {
        self.f += f;
        self.t += r.cross(f);
    }

    /// The sum of the same points with every force and stiffness times `c`.
    pub fn scaled(&self, c: f64) -> PointSum {
        PointSum {
            f: c * self.f,
            t: c * self.t,
            g: c * self.g,
            k: c * self.k,
            kr: c * self.kr,
            rkr: c * self.rkr,
            rk_asym: c * self.rk_asym,
        }
    }

    /// Adds the sum to the body with dof offset `dof`.
    pub fn apply(&self, loads: &mut Loads, dof: Option<usize>) {
        let Some(o) = dof else { return };
        loads.wrench(dof, &self.f, &self.t);
        if loads.want_jacobian {
            // pp_block with kx and levers summed: [kx, −kx[r]×; [r]×kx, −[r]×kx[r]×] + lever
            add3(&mut loads.k, o, o, &self.k);
            add3(&mut loads.k, o, o + 3, &(-self.kr));
            // [r]× kx = −(kx [r]×)ᵀ for a symmetric kx: the sum's own transpose, negated (and
            // the others' difference from it)
            add3(
                &mut loads.k,
                o + 3,
                o,
                &(self.rk_asym - self.kr.transpose()),
            );
            add3(&mut loads.k, o + 3, o + 3, &(self.g - self.rkr));
        }
    }
}

#[cfg(test)]
mod pair_sums_tests {
    use super::*;

    /// The summed turning terms equal each point's [`Loads::contact_pair`] less its
    /// [`Loads::stiffness_pair`] (here x = 0), to rounding.
    #[test]
    fn summed_turning_terms_are_the_points_terms() {
        let (da, db) = (Some(0), Some(6));
        let pa = Vec3::new(0.1, -0.2, 0.05);
        let pb = Vec3::new(-0.03, 0.4, 0.2);
        let mut each = Loads::new(12, true);
        let mut sums = TurnSums::default();
        for k in 0..7 {
            let t = k as f64;
            let x = Vec3::new((0.7 * t).sin(), 0.3 * t, (1.3 * t).cos()) * 0.02;
            let (ra, rb) = (x - pa, x - pb);
            let f = Vec3::new(1.0 + t, -2.0 * t, 0.5) * 30.0;
            each.contact_pair(da, &ra, db, &rb, &f, &Mat3::zeros());
            sums.add(&ra, &f);
        }
        let mut k = DMatrix::zeros(12, 12);
        sums.apply(&mut k, da, db, &(pa - pb));
        assert!((k - &each.k).amax() < 1e-12 * each.k.amax(), "{}", each.k);
    }

    /// The summed blocks equal each point's [`Loads::stiffness_pair`], to rounding.
    #[test]
    fn summed_pair_blocks_are_the_points_blocks() {
        let (da, db) = (Some(0), Some(6));
        let pa = Vec3::new(0.1, -0.2, 0.05);
        let pb = Vec3::new(-0.03, 0.4, 0.2);
        let mut each = Loads::new(12, true);
        let mut sums = PairSums::default();
        for k in 0..7 {
            let t = k as f64;
            let x = Vec3::new((0.7 * t).sin(), 0.3 * t, (1.3 * t).cos()) * 0.02;
            let (ra, rb) = (x - pa, x - pb);
            let kx = Mat3::new(
                1.0 + t,
                0.2,
                -0.3 * t,
                0.5,
                2.0,
                0.1 * t,
                -0.4,
                0.3,
                3.0 - t,
            ) * 1e4;
            each.stiffness_pair(da, &ra, db, &rb, &kx);
            sums.add(&ra, &kx);
        }
        let mut k = DMatrix::zeros(12, 12);
        sums.apply(&mut k, da, db, &(pa - pb));
        assert!((k - &each.k).amax() < 1e-9 * each.k.amax(), "{}", each.k);
    }
}
