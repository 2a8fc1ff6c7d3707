//! Candidate search for sampled contacts: which samples of body A can touch target B.
//!
//! A candidate list (samples inside B, to `FULL_FAR` deep, or less than its reach outside it,
//! at a reference relative pose) stays exact until some sample may have moved nearly the reach
//! less the slack and the depths reported outside it (see [`SampleSearch::hits_into`]),
//! relative to B, bounded by `‖ΔR‖_F r_max + |Δt|`; it is then rebuilt, by flood fill from the
//! previous list or, if that finds nothing, by a full search culling whole clusters of samples
//! first. The reach is the skin beyond the nearest sample: the skin while the contact is
//! closed, and while it hovers open (up to `HOVER` away) the list holds the samples that may
//! touch soonest. Only farther off is the list empty: each cluster then keeps its own lower
//! bound of its samples' distance and its own reference pose, and so does each sample: a
//! cluster whose centre may have come near is opened, and only its samples that may have come
//! near (by their own exact displacement since the reference pose) are measured again.
//! Results never depend on when the list was built: every candidate is evaluated exactly, and
//! a non-candidate is provably outside B. The lists hold the target's flat (faceted) distance;
//! the smooth distance the hits report differs from it by at most the target's
//! [`Target::smooth_slack`] (by the faces' own [`Target::near_slack`] near where a sample was
//! measured), and the depth bounds carried from pose to pose are the flat distance's
//! (1-Lipschitz; the smooth one can step by up to the slack where the closest face changes).

use crate::geometry::query::SLACK_NEAR;
use crate::geometry::target::Target;
use crate::math::{Mat3, Vec3};
use crate::mech::Pose;
use std::sync::Arc;

mod lists;

/// How far (m) the full search of an empty list measures the samples' clearance.
const FULL_FAR: f64 = 5e-3;

/// A lifted-off contact whose nearest sample is within this clearance (m) of the target keeps
/// a candidate list of the samples within the skin beyond the nearest one, rather than
/// per-cluster bounds: with the insert sliding ≈ 0.4 mm per degree under a condyle hovering
/// above it, the bounds would have most clusters measured again at every angle (a lifted-off
/// compartment cost more than one in contact). The list's reach stays within `FULL_FAR`, the
/// radius of its queries.
const HOVER: f64 = FULL_FAR - 0.1e-3;

/// An empty list's clusters are checked against at most this many reference poses before the
/// full search runs again.
const MAX_CLUSTER_REFS: usize = 16;

/// A hit query measures each candidate out to at least this distance (m): one found outside
/// then keeps its measured clearance as its bound, which lasts until it may have moved that
/// far. Measured only to its own depth bound, a candidate outside learned no more than that
/// bound, which the next evaluation's motion lifted above zero again: every candidate near
/// the surface was measured at every evaluation, most through the hierarchy (a foundation
/// flexion: 0.4 M hierarchy searches).
const PROBE: f64 = 1e-3;

/// The angle θ of R R₀ᵀ, from ‖R − R₀‖_F = 2√2 sin(θ/2): |(R − R₀) x| ≤ θ |x|.
fn rotation_angle(r: &Mat3, r0: &Mat3) -> f64 {
    2.0 * ((r - r0).norm() / (2.0 * std::f64::consts::SQRT_2))
        .min(1.0)
        .asin()
}

/// Whether every entry of `rel` is finite. A solver's diverging trial can pose a body at
/// infinity, where the motion from it (∞ − ∞) is NaN: a bound carried by a NaN motion would
/// pass every test it fails (comparisons with NaN are false) and keep a cluster that touches
/// out of the search for good. A search at such a pose finds nothing and forgets its cache.
fn is_finite_pose(rel: &Pose) -> bool {
    rel.r.iter().chain(rel.p.iter()).all(|x| x.is_finite())
}

/// The motion from a reference pose to the current one: a sample x moved by
/// (R − R₀) x + (t − t₀), and the rotation angle θ between them.
type Move = (Mat3, Vec3, f64);

/// The motion from each of the clusters' reference poses to `rel` (the first `poses.len()`
/// entries).
fn moves_since(rel: &Pose, poses: &[Pose]) -> [Move; MAX_CLUSTER_REFS] {
    let mut moves = [(Mat3::zeros(), Vec3::zeros(), 0.0); MAX_CLUSTER_REFS];
    for (m, p) in moves.iter_mut().zip(poses) {
        *m = move_since(rel, p);
    }
    moves
}

/// The motion from the reference pose `p` to `rel` (see [`Move`]).
fn move_since(rel: &Pose, p: &Pose) -> Move {
    (rel.r - p.r, rel.p - p.p, rotation_angle(&rel.r, &p.r))
}

/// A cluster's lower bound `lb` of its members' distances at its reference pose, carried by
/// the motion since: each member moved at most the centre's displacement plus θ times the
/// cluster's radius, and the distance is 1-Lipschitz.
fn carried(lb: f64, (dr, dt, theta): &Move, centre: &Vec3, radius: f64) -> f64 {
    lb - ((dr * centre + dt).norm() + theta * radius)
}

/// A search's per-run state (its candidate list, bounds and walk hints): owned by the run's
/// [`crate::mech::Workspace`], never by the search, so that a search is shared between runs
/// and threads. A default (empty) cache makes the next query search afresh.
#[derive(Debug, Default, Clone)]
pub struct SearchCache {
    reference: Option<Pose>,
    /// (sample, hint triangle, signed distance at the reference pose)
    candidates: Vec<(u32, u32, f64)>,
    /// Scratch: sample visited in the current flood fill (all false between fills).
    seen: Vec<bool>,
    /// Scratch of a flood fill: the samples it set in `seen`, its queue, and the buffer the
    /// next list is built in (the last list's, reused).
    visited: Vec<u32>,
    queue: Vec<(u32, Option<u32>)>,
    spare: Vec<(u32, u32, f64)>,
    /// Lower bound of every non-candidate's signed distance at the reference pose (m).
    margin: f64,
    /// The distance (m) below which the next flood fill lists a sample: the skin beyond the
    /// list's nearest sample while that hovers outside the target (at most `HOVER` away),
    /// else the skin; 0 before the first list.
    reach: f64,
    /// The smallest flat distance of any sample at `reference` (m), NaN if the list does not
    /// prove it.
    nearest: f64,
    /// Per candidate: an upper bound of its penetration depth at `last_eval` (m).
    ub: Vec<f64>,
    /// Per candidate: the slack in its bound and how far it may still move with it.
    near: Vec<NearSlack>,
    /// The relative pose of the last evaluation.
    last_eval: Option<Pose>,
    /// A lower bound of the deepest penetration at `last_eval` (m).
    lb_max: f64,
    /// Per cluster: the target triangle nearest its centre at the last full search (walk
    /// hint), u32::MAX if none.
    cluster_hints: Vec<u32>,
    /// While `candidates` is empty, per cluster: a lower bound of its samples' signed distance
    /// (m) at the pose `cluster_poses[cluster_ref[k]]` (empty otherwise).
    cluster_lb: Vec<f64>,
    cluster_ref: Vec<u8>,
    cluster_poses: Vec<Pose>,
    /// While `candidates` is empty, per sample: a lower bound of its signed distance (m) at its
    /// cluster's reference pose.
    sample_lb: Vec<f64>,
    /// With interpolated normals: per hit of the last hit query, the signed distance's
    /// gradient (world), along which the depth falls (the hits' `n` is the normal).
    gradients: Vec<Vec3>,
    /// With the island guard: per cluster, a lower bound of its members' flat distances and
    /// the pose it holds at (empty until the first guarded fill; cleared by a full search).
    guard: Vec<(f64, Pose)>,
    /// Per sample: the flat distance the last flood fill measured (for the samples it
    /// visited; `FULL_FAR` where none within it).
    fill_sd: Vec<f64>,
    /// Scratch of [`order_by_sample`]: a bit per sample, each listed sample's place in the
    /// list, and the ordered list being built.
    order_bits: Vec<u64>,
    order_slot: Vec<u32>,
    order_out: Vec<(u32, u32, f64)>,
}

/// Orders a candidate list by sample index (its samples are distinct; the order
/// `sort_unstable_by_key(|c| c.0)` gives) through a bitset of the `n` samples read word by
/// word: linear in n / 64 and the list, where a comparison sort took ≈ 100 instructions an
/// entry. The cache's order scratch is reused.
fn order_by_sample(list: &mut Vec<(u32, u32, f64)>, n: usize, cache: &mut SearchCache) {
    let words = n.div_ceil(64);
    let (bits, slot, out) = (
        &mut cache.order_bits,
        &mut cache.order_slot,
        &mut cache.order_out,
    );
    bits.clear();
    bits.resize(words, 0);
    if slot.len() < n {
        slot.resize(n, 0);
    }
    for (k, c) in list.iter().enumerate() {
        let i = c.0 as usize;
        bits[i / 64] |= 1 << (i % 64);
        slot[i] = k as u32;
    }
    out.clear();
    for (w, &word) in bits.iter().enumerate() {
        let mut b = word;
        while b != 0 {
            let i = w * 64 + b.trailing_zeros() as usize;
            out.push(list[slot[i] as usize]);
            b &= b - 1;
        }
    }
    std::mem::swap(list, out);
}

impl SearchCache {
    /// Per hit of the last hit query of a search with interpolated normals
    /// ([`SampleSearch::with_interpolated_normals`]), the signed distance's gradient (world);
    /// empty otherwise.
    pub fn gradients(&self) -> &[Vec3] {
        &self.gradients
    }
}

/// The slack a candidate's depth bound carries: its faces' ([`Target::near_slack`]) while
/// the sample stays near the face it was measured on, else the whole target's.
#[derive(Debug, Clone, Copy, Default)]
struct NearSlack {
    /// The slack in the bound (m).
    slack: f64,
    /// The flat distance it was measured at, unsigned (m).
    flat: f64,
    /// How much farther the sample may move before the bound takes the whole target's slack
    /// (m; infinite once it has).
    travel: f64,
}

impl NearSlack {
    /// A sample measured at flat distance `flat` on face `face`.
    fn measured(search: &SampleSearch, target: &Target, face: u32, flat: f64) -> NearSlack {
        NearSlack {
            slack: search.near_slack(target, face, flat),
            flat: flat.abs(),
            travel: search.near_travel(target, flat),
        }
    }

    /// A bound with the whole target's slack `slack` (at distance `flat`).
    fn whole(slack: f64, flat: f64) -> NearSlack {
        NearSlack {
            slack,
            flat: flat.abs(),
            travel: f64::INFINITY,
        }
    }
}

/// A search's samples (COM-relative coordinates of A) and the target they are measured
/// against, with B's centre of mass in the target's geometry frame (a target point is the
/// local point plus `com`).
#[derive(Debug, Clone, Copy)]
pub struct SampleTarget<'a> {
    /// The samples.
    pub samples: &'a [Vec3],
    /// The target.
    pub target: &'a Target,
    /// B's centre of mass in the target's frame (m).
    pub com: &'a Vec3,
}

/// Which samples a hit query reports: those deeper than `min_depth` (m; 0: penetrating,
/// negative: also those within −`min_depth` outside), and with `window`, only those not
/// provably shallower than the deepest by more than it.
#[derive(Debug, Clone, Copy)]
pub struct HitFilter {
    /// The window below the deepest sample (m), if any.
    pub window: Option<f64>,
    /// The least depth reported (m).
    pub min_depth: f64,
}

/// A penetrating sample.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Sample index.
    pub idx: u32,
    /// Penetration depth (m; negative outside).
    pub depth: f64,
    /// The direction the contact's force takes (world): the target's outward normal — the
    /// distance's gradient, or with [`SampleSearch::with_interpolated_normals`] the mesh's
    /// interpolated normal at the closest point.
    pub n: Vec3,
    /// The derivative of `n` with the sample's position (world, 1/m): the signed distance's
    /// Hessian, or the interpolated normal's derivative (not symmetric).
    pub h: Mat3,
}

/// The candidate search of one sampled contact: its samples' clusters and adjacency
/// (immutable; the per-run lists and bounds are a [`SearchCache`] the caller owns).
#[derive(Debug, Clone)]
pub struct SampleSearch {
    /// Skin (m).
    pub skin: f64,
    /// Use the target's smooth signed distance.
    pub smooth: bool,
    /// Report the target mesh's interpolated normal as the hits' force direction.
    pub interpolated: bool,
    /// Per cluster: its centre (m).
    centres: Vec<Vec3>,
    /// Per cluster: its radius about the centre (m) and its members (shared by moved copies).
    clusters: Arc<[(f64, Vec<u32>)]>,
    /// Per sample: its distance from its cluster's centre (m).
    offsets: Arc<[f64]>,
    centroid: Vec3,
    r_max: f64,
    neighbours: Option<Arc<[Vec<u32>]>>,
    /// Whether a flood fill's list is checked for regions of contact apart from it
    /// ([`SampleSearch::with_island_guard`]).
    pub island_guard: bool,
}

impl SampleSearch {
    /// Prepares the search for the given samples (COM-relative coordinates of A).
    pub fn new(samples: &[Vec3], skin: f64, smooth: bool) -> SampleSearch {
        let centroid = samples.iter().sum::<Vec3>() / samples.len().max(1) as f64;
        let clusters = cluster(samples, 3e-3);
        let mut offsets = vec![0.0; samples.len()];
        for (c, _, members) in &clusters {
            for &i in members {
                offsets[i as usize] = (samples[i as usize] - c).norm();
            }
        }
        SampleSearch {
            skin,
            smooth,
            interpolated: false,
            centres: clusters.iter().map(|c| c.0).collect(),
            clusters: clusters.into_iter().map(|(_, r, m)| (r, m)).collect(),
            offsets: offsets.into(),
            centroid,
            r_max: samples
                .iter()
                .map(|s| (s - centroid).norm())
                .fold(0.0, f64::max),
            neighbours: None,
            island_guard: false,
        }
    }

    /// Gives the samples' adjacency (e.g. the sampled mesh's edges): candidate lists are then
    /// rebuilt by flood fill from the previous list, which costs in proportion to the list,
    /// not to all samples. This assumes the samples within the skin of the target form
    /// regions connected through the adjacency that move continuously (a condyle on a dish);
    /// when the previous list is empty the full search runs. A region that appears apart
    /// from the listed ones is not seen until it joins them or the list empties (known:
    /// docs/validation.md, "Contact regions apart from the list"). A foundation's elements
    /// step to the faces across their edges (over shared corners as well, each rebuild would
    /// measure a ring twice as wide).
    pub fn with_neighbours(mut self, neighbours: Vec<Vec<u32>>) -> SampleSearch {
        self.neighbours = Some(neighbours.into());
        self
    }

    /// Checks each list a flood fill builds for regions of contact apart from it: every
    /// cluster of samples keeps a lower bound of its members' distances (the members the fill
    /// measured, the others measured here), carried from pose to pose by the members' motion;
    /// a cluster that may have come within the list's reach has its members the fill did not
    /// reach measured, and those within the reach are listed. Exact where the fill alone is not
    /// (docs/validation.md, "Contact regions apart from the list"); it costs a measurement of
    /// every cluster whose bound the motion used up — little for small steps (a dynamic run), up
    /// to most of the samples at every angle of a quasi-static flexion of a conforming insert.
    pub fn with_island_guard(mut self) -> SampleSearch {
        self.island_guard = true;
        self
    }

    /// Reports the target mesh's interpolated normal at the closest point
    /// ([`Target::interpolated_normal`]) as each hit's force direction `n`, with its derivative
    /// as `h`: continuous where the closest point passes between faces, where the distance's
    /// gradient turns by the faces' angle.
    pub fn with_interpolated_normals(mut self) -> SampleSearch {
        self.interpolated = true;
        self
    }

    /// The same search for its samples moved rigidly by `pose` (x ↦ R x + p): the clusters'
    /// centres and the samples' centroid move with them, the clusters' members, radii and
    /// offsets and the adjacency are unchanged (an empty candidate list).
    pub fn moved(&self, pose: &Pose) -> SampleSearch {
        let mut s = self.clone();
        for c in &mut s.centres {
            *c = pose.apply(c);
        }
        s.centroid = pose.apply(&s.centroid);
        s
    }

    /// How far the depths this search reports (smooth or flat, as `smooth` says) can differ
    /// from the flat distance its lists hold, at flat distance `flat` (m): the target's slack
    /// (about the facets' sagitta), or nothing for flat queries.
    fn slack(&self, target: &Target, flat: f64) -> f64 {
        if self.smooth {
            target.smooth_slack(flat)
        } else {
            0.0
        }
    }

    /// As [`SampleSearch::slack`], for a sample measured on face `face`, carried to later
    /// poses while its closest point stays within [`SLACK_NEAR`] of that face: the slack of
    /// the faces there ([`Target::near_slack`]).
    fn near_slack(&self, target: &Target, face: u32, flat: f64) -> f64 {
        if self.smooth {
            target.near_slack(face, flat)
        } else {
            0.0
        }
    }

    /// How far a sample measured at flat distance `flat` may move before its bound takes the
    /// whole target's slack instead of its faces' ([`SampleSearch::near_slack`]): then its
    /// closest point is still within [`SLACK_NEAR`] of the face it was measured on, or so far
    /// outside that no slack makes it deep (m; 0 when the near slack is never used).
    fn near_travel(&self, target: &Target, flat: f64) -> f64 {
        (0.5 * SLACK_NEAR - self.slack(target, SLACK_NEAR) - flat.abs()).max(0.0)
    }

    /// The distance a list reaches whose nearest sample is `nearest` away (m).
    fn reach_beyond(&self, nearest: f64) -> f64 {
        self.skin + nearest.max(0.0)
    }

    /// The smallest flat signed distance of any sample to the target at relative pose `rel`,
    /// if the candidate list was last rebuilt at exactly this pose and proves it (every other
    /// sample is farther): what [`SampleSearch::clearance`] would measure, for free.
    pub fn nearest_at(&self, cache: &SearchCache, rel: &Pose) -> Option<f64> {
        (cache.reference.as_ref() == Some(rel) && cache.nearest.is_finite())
            .then_some(cache.nearest)
    }

    /// The smallest signed distance of any sample to the target at relative pose `rel`
    /// (negative when penetrating; interferences deeper than 5 mm are not seen) if it is below
    /// `below`, else `below` (or more). A hovering candidate list answers alone when the
    /// samples off it cannot be below the answer (their margin at the list's pose less the
    /// motion since). Else every cluster's centre is measured (a lower bound of its members'
    /// distances, the distance being 1-Lipschitz) but for those a far contact's cluster bounds
    /// (carried from their reference poses by the members' motion since) keep at or above
    /// `below`; then the clusters are opened nearest first, skipping the members that cannot
    /// beat the best distance found so far, until no cluster can. Queries reach only as far as
    /// the best distance so far, on both sides of the surface: a point that may lie deeper
    /// inside than that is measured to the full 5 mm. At a non-finite pose: NaN (the cache
    /// forgotten).
    pub fn clearance(
        &self,
        cache: &mut SearchCache,
        st: &SampleTarget,
        rel: &Pose,
        below: f64,
    ) -> f64 {
        let SampleTarget {
            samples,
            target,
            com,
        } = *st;
        const FAR: f64 = 5e-3;
        if !is_finite_pose(rel) {
            *cache = SearchCache::default();
            return f64::NAN;
        }
        // only distances below the best one so far matter: searching no farther than it (while
        // it is a clearance) keeps a failed walk's hierarchy fallback small; but a query's
        // reach bounds the distance on both sides of the surface, so a point whose lower bound
        // `lb` leaves it possibly deeper inside than `best` is searched to the full reach
        let reach = |best: f64, lb: f64| {
            if best > 0.0 && lb >= -best {
                best.min(FAR)
            } else {
                FAR
            }
        };
        // a hovering list: every other sample was at least `margin` away at the list's pose and
        // has moved at most the bound since, so when that leaves them no chance the listed
        // samples alone give the answer
        if let (Some(r0), false) = (&cache.reference, cache.candidates.is_empty()) {
            let moved = rotation_angle(&rel.r, &r0.r) * self.r_max
                + (rel.apply(&self.centroid) - r0.apply(&self.centroid)).norm();
            let others = cache.margin - moved;
            if others >= below {
                let mut best = below;
                for (i, hint, sd0) in cache.candidates.iter_mut() {
                    let y = rel.apply(&samples[*i as usize]) + com;
                    if let Some(q) =
                        target.query_near(&y, reach(best, *sd0 - moved), Some(*hint), false)
                    {
                        *hint = q.face;
                        best = best.min(q.sd);
                    }
                }
                if others >= best {
                    return best;
                }
            }
        }
        if cache.cluster_hints.len() != self.clusters.len() {
            cache.cluster_hints = vec![u32::MAX; self.clusters.len()];
        }
        // a far contact's cluster bounds (each a lower bound of its members' distances at its
        // reference pose, carried to `rel` by the members' motion since) skip the clusters
        // that cannot be below `below`
        let far = cache.candidates.is_empty() && cache.cluster_lb.len() == self.clusters.len();
        let all_moves = moves_since(rel, &cache.cluster_poses);
        let moves = if far {
            &all_moves[..cache.cluster_poses.len()]
        } else {
            &[]
        };
        // the centres' reach beyond their radius (a centre that may lie deeper inside than
        // that is measured again below)
        let centre_reach = reach(below, 0.0);
        // (lower bound of the members' distances, the centre's distance, k)
        let mut order: Vec<(f64, f64, usize)> = Vec::with_capacity(self.clusters.len());
        let mut recent = u32::MAX;
        for (k, ((radius, _), centre)) in self.clusters.iter().zip(&self.centres).enumerate() {
            if let Some(m) = moves.get(cache.cluster_ref.get(k).map_or(usize::MAX, |&r| r as usize))
            {
                if carried(cache.cluster_lb[k], m, centre, *radius) >= below {
                    continue;
                }
            }
            let c = rel.apply(centre) + com;
            let outside = target.distance_lower_bound(&c);
            if outside > radius + centre_reach {
                continue;
            }
            let qc = lists::measure_centre(
                target,
                &c,
                radius + centre_reach,
                &mut cache.cluster_hints[k],
                &mut recent,
            );
            // no answer: the centre is farther than the reach from the surface, outside (every
            // member is farther than the reach) or, where the bounding box cannot rule it out,
            // perhaps inside, deeper than the members' radius: measured to the full reach
            let qc = match qc {
                Some(qc) => qc,
                None if outside > 0.0 || centre_reach >= FAR => continue,
                None => match target.query(&c, radius + FAR, None, false) {
                    Some(qc) => {
                        recent = qc.face;
                        qc
                    }
                    None => continue,
                },
            };
            order.push((qc.sd - radius, qc.sd, k));
        }
        order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
        let mut best = below;
        for (lb, sd_c, k) in order {
            if lb > best {
                break;
            }
            let (centre, members) = (&self.centres[k], &self.clusters[k].1);
            let mut hint = cache.cluster_hints[k];
            for &i in members {
                // a member this far from the centre cannot beat `best`
                let lb = sd_c - (samples[i as usize] - centre).norm();
                if lb > best {
                    continue;
                }
                let y = rel.apply(&samples[i as usize]) + com;
                if let Some(q) = target.query_near(&y, reach(best, lb), Some(hint), false) {
                    hint = q.face;
                    best = best.min(q.sd);
                }
            }
        }
        best
    }

    /// Samples deeper than `min_depth` (0: penetrating; negative: also those within
    /// −`min_depth` outside) at relative pose `rel` (B-from-A, COM frames); `rb` is B's world
    /// rotation, used to express normals and Hessians in world axes. `com` is B's centre of
    /// mass in its geometry frame.
    ///
    /// `window`: if given, samples that are provably shallower than the deepest one by more
    /// than `window` are not evaluated (for a smooth maximum with temperature τ and a window of
    /// 40τ their weight is below e⁻⁴⁰ ≈ 4e-18 of the deepest sample's: below rounding). Each
    /// candidate keeps an upper bound of its depth, valid at the last evaluation and inflated
    /// by the motion bound since; the deepest exact depth gives the lower bound of the maximum.
    pub fn hits(
        &self,
        cache: &mut SearchCache,
        st: &SampleTarget,
        rel: &Pose,
        rb: &Mat3,
        filter: HitFilter,
    ) -> Vec<Hit> {
        let mut hits = Vec::new();
        self.hits_into(cache, st, rel, rb, filter, &mut hits);
        hits
    }

    /// As [`SampleSearch::hits`], into `hits` (cleared first; no allocation once it has grown).
    /// At a non-finite pose: no hits, the cache forgotten ([`is_finite_pose`]).
    pub fn hits_into(
        &self,
        cache: &mut SearchCache,
        st: &SampleTarget,
        rel: &Pose,
        rb: &Mat3,
        filter: HitFilter,
        hits: &mut Vec<Hit>,
    ) {
        let SampleTarget {
            samples,
            target,
            com,
        } = *st;
        let HitFilter { window, min_depth } = filter;
        hits.clear();
        if !is_finite_pose(rel) {
            *cache = SearchCache::default();
            return;
        }
        // every sample moved at most θ r_max + |Δ centroid|
        let bound = |r0: &Pose| {
            rotation_angle(&rel.r, &r0.r) * self.r_max
                + (rel.apply(&self.centroid) - r0.apply(&self.centroid)).norm()
        };
        let stale = match &cache.reference {
            None => true,
            Some(_) if cache.candidates.is_empty() && !cache.cluster_lb.is_empty() => {
                !self.recheck_clusters(st, rel, cache)
            }
            // every other sample's flat distance was at least the margin and fell by at most
            // the motion; reported depths (smooth ones within the slack of the flat) start at
            // `min_depth`: the list answers while the motion stays below the margin less the
            // slack and the depths reported outside (a tenth to spare)
            Some(r0) => {
                bound(r0) > 0.9 * (cache.margin + min_depth - self.slack(target, cache.margin))
            }
        };
        if stale {
            self.refresh(st, rel, cache);
        }
        // since the last evaluation every sample moved at most `e`; the flat distance is
        // 1-Lipschitz, so each depth bound (the flat depth plus the slack) grows by `e` and the
        // deepest lower bound (the flat depth less the slack) shrinks by at most `e`
        // (the slack grows with the distance: by its slope times the motion)
        let e = cache.last_eval.as_ref().map(bound).unwrap_or(0.0);
        let grow = if self.smooth {
            e * (1.0 + target.slack_slope())
        } else {
            e
        };
        cache.lb_max -= grow;
        let SearchCache {
            candidates,
            ub,
            near,
            lb_max,
            gradients,
            ..
        } = cache;
        gradients.clear();
        let floor = window.map(|w| *lb_max - w).unwrap_or(f64::NEG_INFINITY);
        let mut deepest = f64::NEG_INFINITY;
        let slack = |flat: f64| self.slack(target, flat);
        let turned = *rb != Mat3::identity();
        for (((i, hint, _), u), nr) in candidates.iter_mut().zip(ub.iter_mut()).zip(near) {
            *u += grow;
            // beyond its faces' neighbourhood a bound takes the whole target's slack
            nr.travel -= e;
            if nr.travel < 0.0 {
                let whole = slack(nr.flat);
                if whole > nr.slack {
                    *u += whole - nr.slack;
                    nr.slack = whole;
                }
                nr.travel = f64::INFINITY;
            }
            if *u <= min_depth || *u < floor {
                continue;
            }
            let y = rel.apply(&samples[*i as usize]) + com;
            let reach = u.max(-min_depth).max(PROBE);
            let radius = reach + slack(reach) + 1e-12;
            // matched by reference: the answer is read in place, not moved
            match &target.query_near(&y, radius, Some(*hint), self.smooth) {
                Some(q) => {
                    *hint = q.face;
                    // carried to later poses by the flat distance, which is 1-Lipschitz (the
                    // smooth one may step by up to the slack where the closest face changes:
                    // the slack of the faces near this one while it stays near them)
                    *nr = NearSlack::measured(self, target, q.face, q.flat);
                    *u = -q.flat + nr.slack;
                    deepest = deepest.max(-q.flat - nr.slack);
                    if -q.sd > min_depth {
                        let (n, h) = if self.interpolated {
                            gradients.push(if turned { rb * q.normal } else { q.normal });
                            target.interpolated_normal(q)
                        } else {
                            (q.normal, q.hessian)
                        };
                        hits.push(if turned {
                            Hit {
                                idx: *i,
                                depth: -q.sd,
                                n: rb * n,
                                h: rb * h * rb.transpose(),
                            }
                        } else {
                            Hit {
                                idx: *i,
                                depth: -q.sd,
                                n,
                                h,
                            }
                        });
                    }
                }
                // farther than `radius` from the surface, outside: depth below −radius + slack
                // (twice the slack, to spare)
                None => {
                    *u = -radius + 2.0 * slack(radius);
                    *nr = NearSlack::whole(2.0 * slack(radius), radius);
                }
            }
        }
        *lb_max = lb_max.max(deepest);
        cache.last_eval = Some(*rel);
    }
}

/// Groups points into grid cells of `size` (m): (centre, radius, members).
fn cluster(points: &[Vec3], size: f64) -> Vec<(Vec3, f64, Vec<u32>)> {
    let mut map: std::collections::BTreeMap<[i64; 3], Vec<u32>> = std::collections::BTreeMap::new();
    for (i, p) in points.iter().enumerate() {
        let key = [
            (p.x / size).floor() as i64,
            (p.y / size).floor() as i64,
            (p.z / size).floor() as i64,
        ];
        map.entry(key).or_default().push(i as u32);
    }
    map.into_values()
        .map(|m| {
            let c = m.iter().map(|&i| points[i as usize]).sum::<Vec3>() / m.len() as f64;
            let r = m
                .iter()
                .map(|&i| (points[i as usize] - c).norm())
                .fold(0.0, f64::max);
            (c, r, m)
        })
        .collect()
}

#[cfg(test)]
mod tests;
