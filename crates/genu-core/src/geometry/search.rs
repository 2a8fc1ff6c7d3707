//! Candidate search for sampled contacts: which samples of body A can touch target B.
//!
//! A candidate list (samples inside B, to `FULL_FAR` deep, or less than its reach outside it,
//! at a reference relative pose) stays exact until some sample may have moved half the reach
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
//! [`Target::smooth_slack`], and the depth bounds carried from pose to pose are the flat
//! distance's (1-Lipschitz; the smooth one can step by up to the slack where the closest face
//! changes).

use crate::geometry::target::Target;
use crate::math::{Mat3, Vec3};
use crate::mech::Pose;
use std::sync::Arc;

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

/// The angle θ of R R₀ᵀ, from ‖R − R₀‖_F = 2√2 sin(θ/2): |(R − R₀) x| ≤ θ |x|.
fn rotation_angle(r: &Mat3, r0: &Mat3) -> f64 {
    2.0 * ((r - r0).norm() / (2.0 * std::f64::consts::SQRT_2))
        .min(1.0)
        .asin()
}

/// The motion from a reference pose to the current one: a sample x moved by
/// (R − R₀) x + (t − t₀), and the rotation angle θ between them.
type Move = (Mat3, Vec3, f64);

/// The motion from each of the clusters' reference poses to `rel` (the first `poses.len()`
/// entries).
fn moves_since(rel: &Pose, poses: &[Pose]) -> [Move; MAX_CLUSTER_REFS] {
    let mut moves = [(Mat3::zeros(), Vec3::zeros(), 0.0); MAX_CLUSTER_REFS];
    for (m, p) in moves.iter_mut().zip(poses) {
        *m = (rel.r - p.r, rel.p - p.p, rotation_angle(&rel.r, &p.r));
    }
    moves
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
    /// Scratch: sample visited in the current flood fill.
    seen: Vec<bool>,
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
}

/// A penetrating sample.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Sample index.
    pub idx: u32,
    /// Penetration depth (m; negative outside).
    pub depth: f64,
    /// Target's outward normal (world).
    pub n: Vec3,
    /// Hessian of the target's signed distance (world, 1/m).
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
    /// Per cluster: its centre (m).
    centres: Vec<Vec3>,
    /// Per cluster: its radius about the centre (m) and its members (shared by moved copies).
    clusters: Arc<[(f64, Vec<u32>)]>,
    /// Per sample: its distance from its cluster's centre (m).
    offsets: Arc<[f64]>,
    centroid: Vec3,
    r_max: f64,
    neighbours: Option<Arc<[Vec<u32>]>>,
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
            centres: clusters.iter().map(|c| c.0).collect(),
            clusters: clusters.into_iter().map(|(_, r, m)| (r, m)).collect(),
            offsets: offsets.into(),
            centroid,
            r_max: samples
                .iter()
                .map(|s| (s - centroid).norm())
                .fold(0.0, f64::max),
            neighbours: None,
        }
    }

    /// Gives the samples' adjacency (e.g. the sampled mesh's edges): candidate lists are then
    /// rebuilt by flood fill from the previous list, which costs in proportion to the list,
    /// not to all samples. This assumes the samples within the skin of the target form
    /// connected regions that move continuously (a condyle on a dish); when the previous list
    /// is empty the full search runs.
    pub fn with_neighbours(mut self, neighbours: Vec<Vec<u32>>) -> SampleSearch {
        self.neighbours = Some(neighbours.into());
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

    /// The distance a list reaches whose nearest sample is `nearest` away (m).
    fn reach_beyond(&self, nearest: f64) -> f64 {
        self.skin + nearest.max(0.0)
    }

    /// Flood fill from the previous candidates over the samples' adjacency: pushes to `next`
    /// every sample reached whose distance is below the reach (inside B at any depth: a mesh
    /// query is bounded on both sides of the surface, so the bound is `FULL_FAR`), expanding
    /// from each. The reach starts at `reach` and is lowered to the skin beyond each sample
    /// pushed (the list's own criterion; samples pushed before it fell are left for the caller
    /// to drop). Returns the smallest distance of the samples reached but not pushed.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &self,
        nb: &[Vec<u32>],
        samples: &[Vec3],
        target: &Target,
        com: &Vec3,
        rel: &Pose,
        cache: &mut SearchCache,
        reach: f64,
        next: &mut Vec<(u32, u32, f64)>,
    ) -> f64 {
        cache.seen.clear();
        cache.seen.resize(samples.len(), false);
        let mut queue: Vec<(u32, Option<u32>)> =
            Vec::with_capacity(2 * cache.candidates.len() + 16);
        queue.extend(cache.candidates.iter().map(|&(i, h, _)| (i, Some(h))));
        for &(i, _) in &queue {
            cache.seen[i as usize] = true;
        }
        let mut beyond = f64::INFINITY;
        // the list holds the samples within the skin beyond the nearest one, so once a sample
        // is listed the reach need not exceed the skin beyond it: after a long move (the
        // touch-down's first step, a hovering contact closing in) the fill does not measure
        // every sample within the old, far reach
        let mut reach = reach;
        while let Some((i, hint)) = queue.pop() {
            let y = rel.apply(&samples[i as usize]) + com;
            match target.query_near(&y, FULL_FAR, hint, false) {
                Some(q) if q.sd < reach => {
                    reach = reach.min(self.reach_beyond(q.sd));
                    next.push((i, q.face, q.sd));
                    for &j in &nb[i as usize] {
                        if !cache.seen[j as usize] {
                            cache.seen[j as usize] = true;
                            queue.push((j, Some(q.face)));
                        }
                    }
                }
                Some(q) => beyond = beyond.min(q.sd),
                None => {}
            }
        }
        beyond
    }

    fn refresh(
        &self,
        samples: &[Vec3],
        target: &Target,
        com: &Vec3,
        rel: &Pose,
        cache: &mut SearchCache,
    ) {
        let mut reach = if cache.reach > 0.0 {
            cache.reach
        } else {
            self.skin
        };
        let mut next: Vec<(u32, u32, f64)> = Vec::with_capacity(2 * cache.candidates.len() + 16);
        if let (Some(nb), false) = (&self.neighbours, cache.candidates.is_empty()) {
            let beyond = self.fill(nb, samples, target, com, rel, cache, reach, &mut next);
            if next.is_empty() && beyond <= HOVER {
                // every listed sample moved beyond the reach (a contact lifting off faster
                // than the list follows): fill again to the skin beyond the nearest of them
                reach = self.reach_beyond(beyond);
                self.fill(nb, samples, target, com, rel, cache, reach, &mut next);
            }
        }
        let mut margin = reach;
        if !next.is_empty() {
            // the list reaches the skin beyond its nearest sample: while that hovers outside
            // the target the list holds the samples that may touch soonest
            let nearest = next.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
            if nearest > HOVER {
                next.clear();
            } else {
                let want = self.reach_beyond(nearest);
                if want < reach {
                    next.retain(|c| c.2 < want);
                    margin = want;
                }
                // a wider reach takes effect at the next fill (this one stopped at `reach`)
                cache.reach = want;
            }
        }
        cache.cluster_lb.clear();
        cache.cluster_ref.clear();
        cache.cluster_poses.clear();
        if next.is_empty() {
            // full search, measuring how far each cluster's samples are (up to `FULL_FAR`), so
            // that a lifted-off contact searches a cluster again only when it may have closed
            // that gap
            if cache.cluster_hints.len() != self.clusters.len() {
                cache.cluster_hints = vec![u32::MAX; self.clusters.len()];
            }
            let mut recent = u32::MAX;
            let mut lbs = Vec::with_capacity(self.clusters.len());
            cache.sample_lb.resize(samples.len(), 0.0);
            for k in 0..self.clusters.len() {
                lbs.push(self.scan_cluster(
                    k,
                    samples,
                    target,
                    com,
                    rel,
                    &mut cache.cluster_hints,
                    &mut cache.sample_lb,
                    &mut recent,
                    &mut next,
                ));
            }
            let clear = lbs.iter().copied().fold(f64::INFINITY, f64::min);
            margin = clear.clamp(0.0, FULL_FAR);
            cache.reach = self.skin;
            if next.is_empty() && clear <= HOVER {
                // hovering: measure the samples nearest first (by their clusters' bounds) until
                // no other can be within the skin of the nearest measured (nor of `HOVER`); if
                // the nearest is within `HOVER`, list those within the skin beyond it (every
                // other sample is at least that far), else keep the measurements as the
                // samples' bounds
                let mut order: Vec<usize> = (0..lbs.len())
                    .filter(|&k| lbs[k] < self.reach_beyond(HOVER))
                    .collect();
                order.sort_by(|&a, &b| lbs[a].total_cmp(&lbs[b]).then(a.cmp(&b)));
                let mut near: Vec<(u32, u32, f64)> = Vec::new();
                let mut nearest = f64::INFINITY;
                // no sample whose bound is at least this can be listed
                let mut bound = self.reach_beyond(HOVER);
                for k in order {
                    if lbs[k] >= bound {
                        break;
                    }
                    let mut hint = cache.cluster_hints[k];
                    for &i in &self.clusters[k].1 {
                        if cache.sample_lb[i as usize] >= bound {
                            continue;
                        }
                        let y = rel.apply(&samples[i as usize]) + com;
                        if let Some(q) = target.query_near(
                            &y,
                            FULL_FAR,
                            (hint != u32::MAX).then_some(hint),
                            false,
                        ) {
                            hint = q.face;
                            nearest = nearest.min(q.sd);
                            bound = self.reach_beyond(nearest.min(HOVER));
                            near.push((i, q.face, q.sd));
                        }
                    }
                }
                if nearest <= HOVER {
                    let want = self.reach_beyond(nearest);
                    next.extend(near.into_iter().filter(|c| c.2 < want));
                    margin = want;
                    cache.reach = want;
                } else {
                    for &(i, _, sd) in &near {
                        cache.sample_lb[i as usize] = cache.sample_lb[i as usize].max(sd);
                    }
                    for (lb, (_, members)) in lbs.iter_mut().zip(self.clusters.iter()) {
                        *lb = members
                            .iter()
                            .map(|&i| cache.sample_lb[i as usize])
                            .fold(f64::INFINITY, f64::min);
                    }
                }
            } else if !next.is_empty() {
                margin = margin.min(self.skin);
            }
            if next.is_empty() {
                cache.cluster_ref = vec![0; lbs.len()];
                cache.cluster_lb = lbs;
                cache.cluster_poses.push(*rel);
            }
        }
        next.sort_unstable_by_key(|c| c.0);
        // the list's nearest sample is the nearest of all when no other can be nearer
        let nearest = next.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
        cache.nearest = if nearest <= margin { nearest } else { f64::NAN };
        let slack = |flat: f64| self.slack(target, flat);
        cache.ub = next.iter().map(|c| -c.2 + slack(c.2)).collect();
        cache.lb_max = next
            .iter()
            .map(|c| -c.2 - slack(c.2))
            .fold(f64::NEG_INFINITY, f64::max);
        cache.candidates = next;
        cache.reference = Some(*rel);
        cache.last_eval = Some(*rel);
        cache.margin = margin;
    }

    /// Searches cluster `k` at `rel`: pushes its samples within the skin to `next`, leaves a
    /// lower bound of each other sample's signed distance in `sample_lb` and returns their
    /// smallest (the members' own distances are measured out to `FULL_FAR`; a cluster farther
    /// away gives its members' bounds from the centre's distance and their offsets from it).
    /// Walks start where the cluster's centre was nearest last time, or else from the last
    /// cluster's answer (`recent`; a hierarchy search out to radius + `FULL_FAR` costs tens of
    /// walks).
    #[allow(clippy::too_many_arguments)]
    fn scan_cluster(
        &self,
        k: usize,
        samples: &[Vec3],
        target: &Target,
        com: &Vec3,
        rel: &Pose,
        hints: &mut [u32],
        sample_lb: &mut [f64],
        recent: &mut u32,
        next: &mut Vec<(u32, u32, f64)>,
    ) -> f64 {
        let ((radius, members), centre) = (&self.clusters[k], &self.centres[k]);
        let c = rel.apply(centre) + com;
        // every member is within its offset of the centre, and the distance is 1-Lipschitz
        let from_centre = |sd_c: f64, sample_lb: &mut [f64]| {
            let mut clear = f64::INFINITY;
            for &i in members {
                let b = sd_c - self.offsets[i as usize];
                sample_lb[i as usize] = b;
                clear = clear.min(b);
            }
            clear
        };
        let lb = target.distance_lower_bound(&c);
        if lb > radius + FULL_FAR {
            return from_centre(lb, sample_lb);
        }
        let hint = if hints[k] != u32::MAX {
            hints[k]
        } else {
            *recent
        };
        // a centre with no surface near still leaves the face its walk ended on: the next
        // search of this cluster walks from there, not from another cluster's answer
        let (qc, end) = target.query_near_ending(
            &c,
            radius + FULL_FAR,
            (hint != u32::MAX).then_some(hint),
            false,
        );
        if let Some(f) = end {
            hints[k] = f;
        }
        let Some(qc) = qc else {
            return from_centre(radius + FULL_FAR, sample_lb);
        };
        hints[k] = qc.face;
        *recent = qc.face;
        if qc.sd > radius + self.skin {
            return from_centre(qc.sd, sample_lb);
        }
        let mut clear = FULL_FAR;
        for &i in members {
            let y = rel.apply(&samples[i as usize]) + com;
            let d = match target.query_near(&y, FULL_FAR, Some(qc.face), false) {
                Some(q) if q.sd < self.skin => {
                    next.push((i, q.face, q.sd));
                    q.sd
                }
                Some(q) => q.sd,
                None => FULL_FAR,
            };
            sample_lb[i as usize] = d;
            if d >= self.skin {
                clear = clear.min(d);
            }
        }
        clear
    }

    /// For an empty list: searches again the clusters that may have come within half the
    /// skin since their reference pose, at `rel` — the distance is 1-Lipschitz, and a cluster's
    /// samples moved at most its centre's displacement plus the rotation angle times its radius.
    /// In such a cluster each sample is measured again only if its own displacement may have
    /// brought it within half the skin; the others carry their bounds, lowered by that
    /// displacement, to `rel`. Returns false when the list must be rebuilt: a sample came within
    /// the skin, or the clusters hold too many reference poses.
    fn recheck_clusters(
        &self,
        samples: &[Vec3],
        target: &Target,
        com: &Vec3,
        rel: &Pose,
        cache: &mut SearchCache,
    ) -> bool {
        let moves = moves_since(rel, &cache.cluster_poses);
        let half = 0.5 * self.skin;
        let mut here: Option<u8> = None;
        // walks start where the cluster's centre was nearest last time, or else from the last
        // answer (a hierarchy search out to radius + `FULL_FAR` costs tens of walks)
        let mut recent = u32::MAX;
        let SearchCache {
            cluster_lb,
            cluster_ref,
            cluster_poses,
            cluster_hints,
            sample_lb,
            ..
        } = cache;
        for (k, ((radius, members), centre)) in self.clusters.iter().zip(&self.centres).enumerate()
        {
            let m = &moves[cluster_ref[k] as usize];
            if carried(cluster_lb[k], m, centre, *radius) >= half {
                continue;
            }
            let (dr, dt, _) = m;
            let r = match here {
                Some(r) => r,
                None if cluster_poses.len() < MAX_CLUSTER_REFS => {
                    cluster_poses.push(*rel);
                    let r = (cluster_poses.len() - 1) as u8;
                    here = Some(r);
                    r
                }
                None => return false,
            };
            // first the members' own bounds, carried to `rel`; then, if some member may have come
            // near, the centre's distance (one walk) bounds them all; the rest are measured
            let mut near = false;
            for &i in members {
                let b = sample_lb[i as usize] - (dr * samples[i as usize] + dt).norm();
                sample_lb[i as usize] = b;
                near |= b < half;
            }
            let mut hint = cluster_hints[k];
            if near {
                let c = rel.apply(centre) + com;
                let start = if hint != u32::MAX { hint } else { recent };
                let (qc, end) = target.query_near_ending(
                    &c,
                    radius + FULL_FAR,
                    (start != u32::MAX).then_some(start),
                    false,
                );
                if let Some(f) = end {
                    hint = f;
                }
                if let Some(q) = &qc {
                    recent = q.face;
                }
                let sd_c = qc.map_or(radius + FULL_FAR, |q| q.sd);
                let mut member_hint = if hint != u32::MAX { hint } else { recent };
                for &i in members {
                    let b = &mut sample_lb[i as usize];
                    *b = b.max(sd_c - self.offsets[i as usize]);
                    if *b >= half {
                        continue;
                    }
                    let y = rel.apply(&samples[i as usize]) + com;
                    *b = match target.query_near(
                        &y,
                        FULL_FAR,
                        (member_hint != u32::MAX).then_some(member_hint),
                        false,
                    ) {
                        Some(q) if q.sd < self.skin => return false,
                        Some(q) => {
                            member_hint = q.face;
                            recent = q.face;
                            q.sd
                        }
                        None => FULL_FAR,
                    };
                }
            }
            let clear = members
                .iter()
                .map(|&i| sample_lb[i as usize])
                .fold(f64::INFINITY, f64::min);
            cluster_hints[k] = hint;
            cluster_lb[k] = clear;
            cluster_ref[k] = r;
        }
        true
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
    /// inside than that is measured to the full 5 mm.
    pub fn clearance(
        &self,
        cache: &mut SearchCache,
        samples: &[Vec3],
        target: &Target,
        com: &Vec3,
        rel: &Pose,
        below: f64,
    ) -> f64 {
        const FAR: f64 = 5e-3;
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
            let hint = if cache.cluster_hints[k] != u32::MAX {
                cache.cluster_hints[k]
            } else {
                recent
            };
            let (qc, end) = target.query_near_ending(
                &c,
                radius + centre_reach,
                (hint != u32::MAX).then_some(hint),
                false,
            );
            if let Some(f) = end {
                cache.cluster_hints[k] = f;
            }
            // no answer: the centre is farther than the reach from the surface, outside (every
            // member is farther than the reach) or, where the bounding box cannot rule it out,
            // perhaps inside, deeper than the members' radius: measured to the full reach
            let qc = match qc {
                Some(qc) => qc,
                None if outside > 0.0 || centre_reach >= FAR => continue,
                None => match target.query(&c, radius + FAR, None, false) {
                    Some(qc) => qc,
                    None => continue,
                },
            };
            recent = qc.face;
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
    #[allow(clippy::too_many_arguments)]
    pub fn hits(
        &self,
        cache: &mut SearchCache,
        samples: &[Vec3],
        target: &Target,
        com: &Vec3,
        rel: &Pose,
        rb: &Mat3,
        window: Option<f64>,
        min_depth: f64,
    ) -> Vec<Hit> {
        let mut hits = Vec::new();
        self.hits_into(
            cache, samples, target, com, rel, rb, window, min_depth, &mut hits,
        );
        hits
    }

    /// As [`SampleSearch::hits`], into `hits` (cleared first; no allocation once it has grown).
    #[allow(clippy::too_many_arguments)]
    pub fn hits_into(
        &self,
        cache: &mut SearchCache,
        samples: &[Vec3],
        target: &Target,
        com: &Vec3,
        rel: &Pose,
        rb: &Mat3,
        window: Option<f64>,
        min_depth: f64,
        hits: &mut Vec<Hit>,
    ) {
        hits.clear();
        // every sample moved at most θ r_max + |Δ centroid|
        let bound = |r0: &Pose| {
            rotation_angle(&rel.r, &r0.r) * self.r_max
                + (rel.apply(&self.centroid) - r0.apply(&self.centroid)).norm()
        };
        let stale = match &cache.reference {
            None => true,
            Some(_) if cache.candidates.is_empty() && !cache.cluster_lb.is_empty() => {
                !self.recheck_clusters(samples, target, com, rel, cache)
            }
            Some(r0) => bound(r0) > 0.5 * cache.margin,
        };
        if stale {
            self.refresh(samples, target, com, rel, cache);
        }
        // since the last evaluation every sample moved at most `e`; the flat distance is
        // 1-Lipschitz, so each depth bound (the flat depth plus the slack) grows by `e` and the
        // deepest lower bound (the flat depth less the slack) shrinks by at most `e`
        let e = cache.last_eval.as_ref().map(bound).unwrap_or(0.0);
        cache.lb_max -= e;
        let SearchCache {
            candidates,
            ub,
            lb_max,
            ..
        } = cache;
        let floor = window.map(|w| *lb_max - w).unwrap_or(f64::NEG_INFINITY);
        let mut deepest = f64::NEG_INFINITY;
        let slack = |flat: f64| self.slack(target, flat);
        let turned = *rb != Mat3::identity();
        for ((i, hint, _), u) in candidates.iter_mut().zip(ub.iter_mut()) {
            *u += e;
            if *u <= min_depth || *u < floor {
                continue;
            }
            let y = rel.apply(&samples[*i as usize]) + com;
            let reach = u.max(-min_depth);
            let radius = reach + slack(reach);
            match target.query_near(&y, radius, Some(*hint), self.smooth) {
                Some(q) => {
                    *hint = q.face;
                    // carried to later poses by the flat distance, which is 1-Lipschitz (the
                    // smooth one may step by up to the slack where the closest face changes)
                    *u = -q.flat + slack(q.flat);
                    deepest = deepest.max(-q.flat - slack(q.flat));
                    if -q.sd > min_depth {
                        hits.push(if turned {
                            Hit {
                                idx: *i,
                                depth: -q.sd,
                                n: rb * q.normal,
                                h: rb * q.hessian * rb.transpose(),
                            }
                        } else {
                            Hit {
                                idx: *i,
                                depth: -q.sd,
                                n: q.normal,
                                h: q.hessian,
                            }
                        });
                    }
                }
                // farther than `radius` from the surface, outside: depth below −radius + slack
                // (twice the slack, to spare)
                None => *u = -radius + 2.0 * slack(radius),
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
mod tests {
    use super::*;
    use crate::math::exp_so3;

    /// A 41 × 41 grid of samples at 1 mm in the plane y = 0, with its grid adjacency.
    fn plate() -> (Vec<Vec3>, Vec<Vec<u32>>) {
        let n = 41usize;
        let mut pts = Vec::new();
        let mut nb = Vec::new();
        for i in 0..n {
            for j in 0..n {
                pts.push(Vec3::new(
                    (i as f64 - 20.0) * 1e-3,
                    0.0,
                    (j as f64 - 20.0) * 1e-3,
                ));
                let mut v = Vec::new();
                for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                    let (a, b) = (i as i64 + di, j as i64 + dj);
                    if a >= 0 && b >= 0 && a < n as i64 && b < n as i64 {
                        v.push((a as usize * n + b as usize) as u32);
                    }
                }
                nb.push(v);
            }
        }
        (pts, nb)
    }

    /// Along a path that slides and tilts a plate under a sphere while the gap closes to a
    /// penetration and opens again (a compartment touching down and lifting off), a search
    /// that keeps its candidate list and cluster bounds finds exactly the hits of a fresh
    /// search at every pose. The path passes through all three states of the list: empty
    /// with cluster bounds (gap > `HOVER`), hovering and touching.
    #[test]
    fn kept_lists_and_cluster_bounds_find_what_a_fresh_search_finds() {
        let (pts, nb) = plate();
        let radius = 20e-3;
        let target = Target::Sphere {
            centre: Vec3::zeros(),
            radius,
        };
        for smooth in [true, false] {
            let kept = SampleSearch::new(&pts, 50e-6, smooth).with_neighbours(nb.clone());
            let mut kc = SearchCache::default();
            let mut seen_hits = 0;
            let (mut far, mut hovering) = (0, 0);
            for k in 0..400 {
                let t = k as f64 / 399.0;
                // gap from +7 mm down to −40 µm at t = 0.5 and back; sliding ±6 mm; tilting
                let gap = -40e-6 + 7.04e-3 * (2.0 * t - 1.0).powi(2);
                let r = exp_so3(&Vec3::new(
                    0.02 * (6.0 * t).sin(),
                    0.3 * t,
                    0.015 * (4.0 * t).cos(),
                ));
                let slide = Vec3::new(6e-3 * (3.0 * t).sin(), 0.0, 2e-3 * t);
                // the plate's centre sits `gap` below the sphere's bottom, shifted by `slide`
                let rel = Pose {
                    r,
                    p: Vec3::new(0.0, -radius - gap, 0.0) + slide,
                };
                let fresh = SampleSearch::new(&pts, 50e-6, smooth).with_neighbours(nb.clone());
                let (mut a, mut b) = (Vec::new(), Vec::new());
                kept.hits_into(
                    &mut kc,
                    &pts,
                    &target,
                    &Vec3::zeros(),
                    &rel,
                    &Mat3::identity(),
                    None,
                    -20e-6,
                    &mut a,
                );
                fresh.hits_into(
                    &mut SearchCache::default(),
                    &pts,
                    &target,
                    &Vec3::zeros(),
                    &rel,
                    &Mat3::identity(),
                    None,
                    -20e-6,
                    &mut b,
                );
                let key = |h: &Vec<Hit>| {
                    h.iter()
                        .map(|x| (x.idx, x.depth.to_bits()))
                        .collect::<Vec<_>>()
                };
                assert_eq!(
                    key(&a),
                    key(&b),
                    "smooth {smooth}, pose {k} (gap {gap:.2e} m)"
                );
                seen_hits += a.len();
                let cache = &kc;
                far += (!cache.cluster_lb.is_empty()) as usize;
                hovering += (a.is_empty() && !cache.candidates.is_empty()) as usize;
            }
            // the path does touch down, hover and lift off beyond `HOVER`
            assert!(seen_hits > 100, "{seen_hits}");
            assert!(far > 20 && hovering > 100, "far {far}, hovering {hovering}");
        }
    }

    /// The smallest flat signed distance of the samples at `rel`, by the hierarchy from every
    /// sample (distances beyond 5 mm unresolved).
    fn brute_clearance(pts: &[Vec3], sdf: &crate::geometry::query::MeshSdf, rel: &Pose) -> f64 {
        pts.iter()
            .filter_map(|x| sdf.query(&rel.apply(x), 5e-3, None, false))
            .map(|q| q.sd)
            .fold(f64::INFINITY, f64::min)
    }

    /// A sphere of `radius` (m) faceted by `n_lat` latitude and 2 `n_lat` longitude steps, as a
    /// mesh target (and its distance structure, for brute-force checks).
    fn faceted_sphere(
        radius: f64,
        n_lat: usize,
    ) -> (std::sync::Arc<crate::geometry::query::MeshSdf>, Target) {
        let mesh =
            crate::geometry::primitives::ellipsoid_mesh(Vec3::repeat(radius), n_lat, 2 * n_lat);
        let sdf = std::sync::Arc::new(crate::geometry::query::MeshSdf::new(mesh, 60.0));
        (sdf.clone(), Target::Mesh(sdf))
    }

    /// Against a mesh (whose queries are bounded on both sides of the surface) a kept list
    /// holds the samples deeper than the skin too: a plate pressed 0.3 mm into a faceted
    /// sphere (six times the skin; facets ≈ 0.5 mm) and slid under it finds
    /// every sample a brute-force scan of all samples finds, with the same depths, at every
    /// pose.
    #[test]
    fn kept_lists_hold_samples_deeper_than_the_skin() {
        let (pts, nb) = plate();
        let radius = 20e-3;
        let (sdf, target) = faceted_sphere(radius, 120);
        let skin = 50e-6;
        let kept = SampleSearch::new(&pts, skin, true).with_neighbours(nb);
        let mut kc = SearchCache::default();
        let mut deepest = 0.0f64;
        for k in 0..120 {
            let t = k as f64 / 119.0;
            // pressing in to 0.3 mm at t = 0.5 while sliding 4 mm and tilting
            let gap = -0.3e-3 + 0.5e-3 * (2.0 * t - 1.0).powi(2);
            let r = exp_so3(&Vec3::new(0.01 * (5.0 * t).sin(), 0.2 * t, 0.01));
            let rel = Pose {
                r,
                p: Vec3::new(4e-3 * t - 2e-3, -radius - gap, 1e-3 * t),
            };
            let mut hits = Vec::new();
            kept.hits_into(
                &mut kc,
                &pts,
                &target,
                &Vec3::zeros(),
                &rel,
                &Mat3::identity(),
                None,
                -20e-6,
                &mut hits,
            );
            let got: Vec<(u32, u64)> = hits.iter().map(|h| (h.idx, h.depth.to_bits())).collect();
            // brute force: every sample, queried from scratch
            let want: Vec<(u32, u64)> = pts
                .iter()
                .enumerate()
                .filter_map(|(i, x)| {
                    let q = sdf.query(&rel.apply(x), 1e-3, None, true)?;
                    (-q.sd > -20e-6).then_some((i as u32, (-q.sd).to_bits()))
                })
                .collect();
            let idx = |v: &[(u32, u64)]| v.iter().map(|h| h.0).collect::<Vec<_>>();
            assert_eq!(idx(&got), idx(&want), "pose {k} (gap {gap:.2e} m)");
            for (a, b) in got.iter().zip(&want) {
                let (da, db) = (f64::from_bits(a.1), f64::from_bits(b.1));
                // the walk and the hierarchy may settle on neighbouring faces of one edge
                assert!(
                    (da - db).abs() < 1e-9,
                    "pose {k}, sample {}: {da} vs {db}",
                    a.0
                );
                deepest = deepest.max(da);
            }
        }
        assert!(deepest > 0.25e-3, "{deepest}");
    }

    /// The clearance stays exact (to the walk's settling on one of an edge's faces) when the
    /// search keeps state: a hovering list or a far contact's cluster bounds, from a search
    /// at a nearby pose. A plate approaches a faceted sphere from 7 mm clear to 0.3 mm deep,
    /// sliding and tilting; at each pose the hits are searched, then the clearance is asked a
    /// little and well further along the path, against a brute-force minimum over all samples,
    /// for bounds above and below the answer. Fails if either shortcut trusts a bound it should
    /// not (checked by inflating the list's margin by 3 mm or halving the cluster bounds'
    /// motion allowance) or if a query's reach, which
    /// bounds the distance on both sides of the surface, hides a sample deeper than the best
    /// clearance found so far.
    #[test]
    fn clearance_with_a_kept_list_or_cluster_bounds_is_exact() {
        let (pts, nb) = plate();
        let radius = 20e-3;
        let (sdf, target) = faceted_sphere(radius, 60);
        let kept = SampleSearch::new(&pts, 50e-6, true).with_neighbours(nb);
        let mut kc = SearchCache::default();
        let pose = |t: f64| {
            // (deeper, the walk's face is not always the nearest: its answer can be deeper by
            // a fraction of a micrometre at 1 mm in)
            let gap = 7e-3 - 7.3e-3 * t.min(1.0);
            let r = exp_so3(&Vec3::new(
                0.03 * (5.0 * t).sin(),
                0.2 * t,
                0.02 * (3.0 * t).cos(),
            ));
            Pose {
                r,
                p: Vec3::new(4e-3 * (2.0 * t).sin(), -radius - gap, 1e-3 * t),
            }
        };
        let (mut far, mut hovering) = (0, 0);
        for k in 0..120 {
            let t = k as f64 / 119.0;
            let mut hits = Vec::new();
            kept.hits_into(
                &mut kc,
                &pts,
                &target,
                &Vec3::zeros(),
                &pose(t),
                &Mat3::identity(),
                None,
                -20e-6,
                &mut hits,
            );
            // a little and well beyond the list's or the bounds' reach
            for dt in [0.002, 0.03, 0.1, 0.3] {
                let rel = pose(t + dt);
                let exact = brute_clearance(&pts, &sdf, &rel);
                // (distances beyond 5 mm are not resolved)
                if exact > 4.95e-3 {
                    continue;
                }
                {
                    let c = &kc;
                    far += (c.candidates.is_empty() && !c.cluster_lb.is_empty()) as usize;
                    hovering += (!c.candidates.is_empty()) as usize;
                }
                for below in [
                    f64::INFINITY,
                    exact + 1e-4,
                    exact + 1e-6,
                    exact - 1e-6,
                    1e-4,
                    -1e-3,
                ] {
                    let got = kept.clearance(&mut kc, &pts, &target, &Vec3::zeros(), &rel, below);
                    if exact < below {
                        assert!(
                            (got - exact).abs() < 1e-9,
                            "pose {k} + {dt}, below {below}: {got} vs {exact}"
                        );
                    } else {
                        assert!(
                            got >= below - 1e-9,
                            "pose {k} + {dt}, below {below}: {got} (exact {exact})"
                        );
                    }
                }
            }
        }
        assert!(far > 10 && hovering > 10, "far {far}, hovering {hovering}");
    }

    /// The clearance is exact when asked for anything above it and answers at least the bound
    /// when asked for less: a plate 1.5 mm under a faceted sphere, tilted, against a
    /// brute-force minimum over all samples.
    #[test]
    fn clearance_is_exact_below_the_bound_and_bounded_above_it() {
        let (pts, _) = plate();
        let radius = 20e-3;
        let (sdf, target) = faceted_sphere(radius, 60);
        let search = SampleSearch::new(&pts, 50e-6, true);
        let mut sc = SearchCache::default();
        let rel = Pose {
            r: exp_so3(&Vec3::new(0.05, 0.1, -0.08)),
            p: Vec3::new(1e-3, -radius - 1.5e-3, -2e-3),
        };
        let exact = brute_clearance(&pts, &sdf, &rel);
        assert!(exact > 1.0e-3 && exact < 1.6e-3, "{exact}");
        for below in [f64::INFINITY, 10e-3, exact + 1e-4] {
            let got = search.clearance(&mut sc, &pts, &target, &Vec3::zeros(), &rel, below);
            assert!(
                (got - exact).abs() < 1e-12,
                "below {below}: {got} vs {exact}"
            );
        }
        for below in [exact - 1e-6, 0.5e-3, 0.0, -1e-3] {
            let got = search.clearance(&mut sc, &pts, &target, &Vec3::zeros(), &rel, below);
            assert!(got >= below, "below {below}: {got}");
        }
    }

    /// A penetration deeper than the clusters' radius is found when only a small clearance is
    /// asked for: a query's reach bounds the distance on both sides of the surface, so a
    /// cluster centre 2 mm inside answers nothing to a query reaching its radius (1.4 mm) plus
    /// the bound, and must be measured again to the full reach. A plate 2 mm into a faceted
    /// sphere, against a brute-force minimum (to 2 µm: this deep, the walk's face is not
    /// always the nearest).
    #[test]
    fn clearance_sees_a_penetration_deeper_than_a_cluster() {
        let (pts, _) = plate();
        let radius = 20e-3;
        let (sdf, target) = faceted_sphere(radius, 60);
        let search = SampleSearch::new(&pts, 50e-6, true);
        let mut sc = SearchCache::default();
        let rel = Pose {
            r: exp_so3(&Vec3::new(0.02, 0.1, -0.03)),
            p: Vec3::new(0.5e-3, -radius + 2.0e-3, 1e-3),
        };
        let exact = brute_clearance(&pts, &sdf, &rel);
        assert!(exact < -1.9e-3 && exact > -2.1e-3, "{exact}");
        for below in [1e-4, 1e-6, 0.0, -1e-3] {
            let got = search.clearance(&mut sc, &pts, &target, &Vec3::zeros(), &rel, below);
            assert!(
                (got - exact).abs() < 2e-6,
                "below {below}: {got} vs {exact}"
            );
        }
    }
}
