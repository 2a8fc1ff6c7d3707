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
use super::{Category, EvalContext, ForceElement};
use crate::geometry::height_grid::{HeightGrid, WIDTH};
use crate::geometry::search::{Hit, SampleSearch, SearchCache};
use crate::geometry::target::Target;
use crate::math::{step, Mat3, Vec3};
use crate::mech::loads::{point_jt, Mat12, PointSum, Vec12};
use crate::mech::{Loads, Pose, Scratch};
use smallvec::SmallVec;

/// The peaks of one evaluation: one or two almost always (a condyle on its dish, and on its
/// rim under a tilted insert), kept off the heap.
type Peaks = SmallVec<[Peak; 2]>;

/// Depths beyond this (m) are not resolved: a node farther than `FAR` outside the target
/// counts as `−FAR`.
const FAR: f64 = 10e-3;

/// Smooth-maximum temperature over the local maxima (m): δ = τ ln(1 + Σ_k (exp(δ_k/τ) − 1)).
const TAU: f64 = 0.5e-6;

/// Peaks shallower than the deepest by more than this carry a weight below e⁻⁴⁰: ignored.
const WINDOW: f64 = 40.0 * TAU;

/// Nodes this far outside the target still seed the search (m): between nodes the surface can
/// dip below the nodes by up to h²/8R (6 µm for a 1 mm grid on a 20 mm radius), so a contact
/// can penetrate while no node does.
const MARGIN: f64 = 20e-6;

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

/// A node's depth: g = −sd, the target's outward normal and the signed distance's Hessian
/// (target geometry frame).
#[derive(Debug, Clone, Copy)]
struct NodeDepth {
    g: f64,
    n: Vec3,
    h: Mat3,
}

/// A [`HertzContact`]'s per-run state (in the run's [`crate::mech::Workspace`]): the candidate
/// search's lists, the last peaks, walk hints and the per-evaluation depth memo.
#[derive(Debug, Default)]
struct PeakState {
    /// The candidate search's lists and bounds.
    search: SearchCache,
    /// The maximisers of the last evaluation (node units).
    peaks: Vec<[f64; 2]>,
    /// Per node: the target triangle that answered last (walk hint), u32::MAX if none.
    hints: Vec<u32>,
    /// Per node: the evaluation (`stamp`) whose depth `memo` and `g` hold.
    seen: Vec<u32>,
    memo: Vec<Option<NodeDepth>>,
    /// Per node: the depth g (−`FAR` for none), as `memo`.
    g: Vec<f64>,
    stamp: u32,
    /// Scratch, kept to avoid allocating per evaluation.
    hits: Vec<Hit>,
    seeds: Vec<[f64; 2]>,
}

/// The deepest point of the interpolated depth field.
struct Peak {
    /// The maximiser (node units).
    s: [f64; 2],
    /// δ (m; negative: the clearance).
    delta: f64,
    stencil: crate::geometry::height_grid::Stencil,
    /// Axes free to move (not held at the grid's border by an outward gradient).
    free: [bool; 2],
}

/// A sampled-surface ↔ target contact.
#[derive(Debug)]
pub struct HertzContact {
    /// Name (e.g. `medial_contact`).
    pub name: String,
    /// Body carrying the sampled surface (A).
    pub body_a: usize,
    /// The sampled surface, COM-relative coordinates of A (m).
    pub grid: HeightGrid,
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
    /// Candidate search over the grid's nodes.
    search: SampleSearch,
}

impl HertzContact {
    /// Creates the contact. `search`: a prepared candidate search over the grid's nodes — one
    /// [`HertzContact::search_for`] built for the same grid, moved rigidly with it
    /// ([`SampleSearch::moved`]) if the grid was (the model caches one per insert surface);
    /// `None` builds it from the grid.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        name: String,
        body_a: usize,
        grid: HeightGrid,
        search: Option<SampleSearch>,
        body_b: usize,
        target: Target,
        target_com: Vec3,
        params: HertzParams,
        friction: Option<Friction>,
    ) -> HertzContact {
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

    /// Depth of node `k` at relative pose `rel` (B-from-A), walking from its hint.
    fn depth(&self, k: usize, rel: &Pose, hints: &mut [u32]) -> Option<NodeDepth> {
        let y = rel.apply(&self.grid.points[k]) + self.target_com;
        // a node not queried before walks from a grid neighbour's triangle (its answer is
        // within a node spacing) rather than searching the hierarchy out to `FAR`
        let nv = self.grid.nv;
        let hint = [k, k.wrapping_sub(1), k + 1, k.wrapping_sub(nv), k + nv]
            .into_iter()
            .filter_map(|j| hints.get(j).copied())
            .find(|&h| h != u32::MAX);
        let q = self.target.query_near(&y, FAR, hint, true)?;
        hints[k] = q.face;
        Some(NodeDepth {
            g: -q.sd,
            n: q.normal,
            h: q.hessian,
        })
    }

    /// The local maxima of the interpolated depth that matter: every node deeper than −`MARGIN`
    /// and within `WINDOW` of the deepest one is known exactly (the candidate search), the discrete maxima
    /// among them seed a projected Newton ascent on ĝ (from the previous evaluation's maximiser
    /// where one lies within 1.5 nodes), and coinciding results are merged. The peaks' window
    /// nodes' depths are left in `st.memo`.
    fn peaks(&self, rel: &Pose, st: &mut PeakState) -> Peaks {
        let PeakState {
            search: cache,
            peaks: last,
            hints,
            seen,
            memo,
            g,
            stamp,
            hits,
            seeds,
        } = st;
        // normals and Hessians in B's frame (the memo's), not turned to the world and back
        self.search.hits_into(
            cache,
            &self.grid.points,
            &self.target,
            &self.target_com,
            rel,
            &Mat3::identity(),
            Some(WINDOW),
            -MARGIN,
            hits,
        );
        if hits.is_empty() {
            last.clear();
            return Peaks::new();
        }
        let nn = self.grid.points.len();
        if hints.len() != nn {
            *hints = vec![u32::MAX; nn];
            *seen = vec![0; nn];
            *memo = vec![None; nn];
            *g = vec![-FAR; nn];
        }
        *stamp = stamp.wrapping_add(1);
        if *stamp == 0 {
            seen.fill(0);
            *stamp = 1;
        }
        let stamp = *stamp;
        for h in hits.iter() {
            let k = h.idx as usize;
            seen[k] = stamp;
            memo[k] = Some(NodeDepth {
                g: h.depth,
                n: h.n,
                h: h.h,
            });
            g[k] = h.depth;
        }
        // discrete maxima among the hits (ties broken by index), looked up by their stamps:
        // only the hits are stamped yet
        let nv = self.grid.nv;
        let find = |k: usize| (seen[k] == stamp).then(|| g[k]);
        seeds.clear();
        for h in hits.iter() {
            let k = h.idx as usize;
            let (i, j) = ((k / nv) as i64, (k % nv) as i64);
            let mut is_max = true;
            'nb: for di in -1..=1i64 {
                for dj in -1..=1i64 {
                    let (a, b) = (i + di, j + dj);
                    if (di, dj) == (0, 0)
                        || a < 0
                        || b < 0
                        || a >= self.grid.nu as i64
                        || b >= nv as i64
                    {
                        continue;
                    }
                    let kn = a as usize * nv + b as usize;
                    if let Some(d) = find(kn) {
                        if d > h.depth || (d == h.depth && kn > k) {
                            is_max = false;
                            break 'nb;
                        }
                    }
                }
            }
            if is_max {
                let node = [i as f64, j as f64];
                let warm = last
                    .iter()
                    .find(|p| (p[0] - node[0]).abs() <= 1.5 && (p[1] - node[1]).abs() <= 1.5);
                let seed = *warm.unwrap_or(&node);
                // maxima warm-started from the same previous peak ascend alike: once
                if !seeds.contains(&seed) {
                    seeds.push(seed);
                }
            }
        }
        let mut depth = |k: usize| -> f64 {
            if seen[k] != stamp {
                seen[k] = stamp;
                memo[k] = self.depth(k, rel, hints);
                g[k] = memo[k].map_or(-FAR, |d| d.g);
            }
            g[k]
        };
        let mut found = Peaks::new();
        for &s0 in seeds.iter() {
            let p = self.ascend(s0, &mut depth);
            match found
                .iter_mut()
                .find(|q| (q.s[0] - p.s[0]).abs() < 0.25 && (q.s[1] - p.s[1]).abs() < 0.25)
            {
                Some(q) if q.delta >= p.delta => {}
                Some(q) => *q = p,
                None => found.push(p),
            }
        }
        found.sort_by(|a, b| a.s[0].total_cmp(&b.s[0]).then(a.s[1].total_cmp(&b.s[1])));
        last.clear();
        last.extend(found.iter().map(|p| p.s));
        found
    }

    /// Value, gradient and Hessian (node units) of ĝ at `s`, and its stencil (separably: first
    /// along v for each row of the window, then along u). `window` caches the window's node
    /// depths: successive points of an ascent mostly share one.
    #[inline]
    fn interpolate(
        &self,
        s: [f64; 2],
        window: &mut Option<([usize; 2], [f64; WIDTH * WIDTH])>,
        depth: &mut impl FnMut(usize) -> f64,
    ) -> (
        (f64, [f64; 2], [f64; 3]),
        crate::geometry::height_grid::Stencil,
    ) {
        let stn = self.grid.stencil(s);
        if window.as_ref().is_none_or(|w| w.0 != stn.first) {
            let mut vals = [0.0; WIDTH * WIDTH];
            for a in 0..WIDTH {
                let row = self.grid.index(stn.first[0] + a, stn.first[1]);
                for b in 0..WIDTH {
                    vals[a * WIDTH + b] = depth(row + b);
                }
            }
            *window = Some((stn.first, vals));
        }
        let vals = &window.as_ref().expect("window filled above").1;
        let (mut r0, mut r1, mut r2) = ([0.0; WIDTH], [0.0; WIDTH], [0.0; WIDTH]);
        for a in 0..WIDTH {
            for b in 0..WIDTH {
                let gi = vals[a * WIDTH + b];
                r0[a] += stn.w[1][b] * gi;
                r1[a] += stn.dw[1][b] * gi;
                r2[a] += stn.ddw[1][b] * gi;
            }
        }
        let dot =
            |x: &[f64; WIDTH], y: &[f64; WIDTH]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
        let (w, dw, ddw) = (&stn.w[0], &stn.dw[0], &stn.ddw[0]);
        (
            (
                dot(w, &r0),
                [dot(dw, &r0), dot(w, &r1)],
                [dot(ddw, &r0), dot(dw, &r1), dot(w, &r2)],
            ),
            stn,
        )
    }

    /// Projected Newton ascent of ĝ from `s` (node units) to a local maximum.
    fn ascend(&self, mut s: [f64; 2], depth: &mut impl FnMut(usize) -> f64) -> Peak {
        let hi = [(self.grid.nu - 1) as f64, (self.grid.nv - 1) as f64];
        let mut window = None;
        let mut cur = self.interpolate(s, &mut window, depth).0;
        let mut free = [true; 2];
        let mut moved = false;
        for _ in 0..60 {
            let (v, g, h) = cur;
            // active set: an axis at the border whose gradient points outwards stays there
            for a in 0..2 {
                free[a] = !((s[a] <= 0.0 && g[a] < 0.0) || (s[a] >= hi[a] && g[a] > 0.0));
            }
            let mut ds = [0.0; 2];
            let (huu, huv, hvv) = (h[0], h[1], h[2]);
            match free {
                [true, true] if huu < 0.0 && huu * hvv - huv * huv > 0.0 => {
                    let det = huu * hvv - huv * huv;
                    ds = [
                        -(hvv * g[0] - huv * g[1]) / det,
                        -(-huv * g[0] + huu * g[1]) / det,
                    ];
                }
                _ => {
                    for a in 0..2 {
                        if free[a] {
                            let haa = if a == 0 { huu } else { hvv };
                            ds[a] = if haa < 0.0 {
                                -g[a] / haa
                            } else {
                                g[a].signum() * 0.5
                            };
                        }
                    }
                }
            }
            let len = ds[0].abs().max(ds[1].abs());
            if len < 1e-6 {
                // converged: ĝ would change by ≈ |G| len² < 1e-17 m (G ≈ h²/R ≈ 1e-5 m per
                // node² for conforming surfaces), below the rounding of ĝ itself, where a trial
                // could no longer be told from the current point; take the last step
                let last = [
                    (s[0] + ds[0]).clamp(0.0, hi[0]),
                    (s[1] + ds[1]).clamp(0.0, hi[1]),
                ];
                moved |= last != s;
                s = last;
                break;
            }
            // at most one cell per step, halved until ĝ does not fall
            if len > 1.0 {
                ds = [ds[0] / len, ds[1] / len];
            }
            let mut t = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                let trial = [
                    (s[0] + t * ds[0]).clamp(0.0, hi[0]),
                    (s[1] + t * ds[1]).clamp(0.0, hi[1]),
                ];
                if trial == s {
                    break;
                }
                let next = self.interpolate(trial, &mut window, depth).0;
                if next.0 >= v {
                    s = trial;
                    cur = next;
                    moved = false;
                    accepted = true;
                    break;
                }
                t *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        let ((delta, _, _), stencil) = if moved {
            self.interpolate(s, &mut window, depth)
        } else {
            (cur, self.grid.stencil(s))
        };
        Peak {
            s,
            delta,
            stencil,
            free,
        }
    }
}

/// m += s x yᵀ on the leading `n` × `n` block.
#[inline]
pub(super) fn outer(m: &mut Mat12, s: f64, x: &Vec12, y: &Vec12, n: usize) {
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
pub(super) fn add_maximiser_motion(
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

/// Friction's dependence on the normal force F_n (its velocity derivative −S āᵀ, its position
/// derivative −K e δ^(e−1) ā, `dfn_dpos`) and on the slip velocity (`fric_jac`), for a friction
/// force `f_fric` at lever `ra` of A (`rb` of B).
#[allow(clippy::too_many_arguments)]
pub(super) fn add_friction_jacobians(
    loads: &mut Loads,
    [da, db]: [Option<usize>; 2],
    [ra, rb]: [&Vec3; 2],
    f_fric: &Vec3,
    fric_jac: &Mat3,
    abar: &Vec12,
    cstep: f64,
    fn_total: f64,
    dfn_dpos: f64,
    n: usize,
) {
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
    fn sampled_body(&self) -> Option<usize> {
        Some(self.body_a)
    }
    fn clearance(&self, ctx: &EvalContext, scratch: &mut Scratch, below: f64) -> Option<f64> {
        let rel = ctx.relative_pose(self.body_b, self.body_a);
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
                    self.search.clearance(
                        &mut st.search,
                        &self.grid.points,
                        &self.target,
                        &self.target_com,
                        &rel,
                        below,
                    )
                }),
            },
        )
    }

    fn eval(&self, ctx: &EvalContext, scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        out.fill(0.0);
        let sa = &ctx.states[self.body_a];
        let sb = &ctx.states[self.body_b];
        let (da, db) = (ctx.bodies[self.body_a].dof, ctx.bodies[self.body_b].dof);
        let rel = ctx.relative_pose(self.body_b, self.body_a);
        let rbm = sb.pose.r;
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
        let HertzParams { k, e, c_max, d_max } = self.params;
        // per window node of each peak: weight (peak weight × interpolation weight), the
        // interpolation weight's gradient, lever arms, a_i = Ĵ_i n_i
        struct N {
            w: f64,
            ra: Vec3,
            rb: Vec3,
            n: Vec3,
            h: Mat3,
        }
        struct P {
            w: f64,
            a: Vec12,
            c: [Vec12; 2],
            gss: [f64; 3],
            free: [bool; 2],
        }
        // B's frame is often the world's (a fixed femur): then nothing needs turning
        let turned = rbm != Mat3::identity();
        // B's levers matter when B has degrees of freedom or turns (the damping's velocity)
        let b_levers = db.is_some() || sb.w != Vec3::zeros();
        let jac = loads.want_jacobian;
        let mut nodes: Vec<N> = Vec::new();
        let mut unit_sum = PointSum::default();
        let mut per_peak: SmallVec<[P; 2]> = SmallVec::new();
        let mut abar = Vec12::zeros();
        let mut xc = Vec3::zeros();
        let mut nsum = Vec3::zeros();
        for (peak, &w_k) in peaks.iter().zip(&wk) {
            let mut pp = P {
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
                    let ra = sa.pose.r * self.grid.points[idx];
                    let x = sa.pose.p + ra;
                    xc += w_k * w * x;
                    let Some(d) = depth else { continue };
                    pp.gss = [
                        pp.gss[0] + hw[0] * d.g,
                        pp.gss[1] + hw[1] * d.g,
                        pp.gss[2] + hw[2] * d.g,
                    ];
                    let rb = x - sb.pose.p;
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
                        nodes.push(N {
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
        // δ̇ = Σ_k w_k Σ_i B_i (−n_i · (v_A(x_i) − v_B(x_i))) = −ā · (v_A, ω_A, v_B, ω_B), as
        // n · (ω × r) = ω · (r × n)
        let ddot = if ctx.damping {
            let vel = Vec12::from_column_slice(&[
                sa.v.x, sa.v.y, sa.v.z, sa.w.x, sa.w.y, sa.w.z, sb.v.x, sb.v.y, sb.v.z, sb.w.x,
                sb.w.y, sb.w.z,
            ]);
            -abar.dot(&vel)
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
        let (rca, rcb) = (xc - sa.pose.p, xc - sb.pose.p);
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
            add_friction_jacobians(
                loads,
                [da, db],
                [&rca, &rcb],
                &f_fric,
                &fric_jac,
                &abar,
                cstep,
                fn_total,
                k * e * delta.powf(e - 1.0),
                n,
            );
        }
    }
}
