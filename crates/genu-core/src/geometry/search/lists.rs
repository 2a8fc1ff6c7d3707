//! Building a sampled contact's candidate lists: by flood fill from the previous list over
//! the samples' adjacency, or by a full search that culls whole clusters first, and the
//! clusters' carried bounds while the list is empty (the invariants in [`super`]).

use super::{
    carried, moves_since, SampleSearch, SampleTarget, SearchCache, FULL_FAR, HOVER,
    MAX_CLUSTER_REFS,
};
use crate::geometry::query::SdQuery;
use crate::geometry::target::Target;
use crate::math::Vec3;
use crate::mech::Pose;

impl SampleSearch {
    /// Flood fill from the previous candidates over the samples' adjacency: pushes to `next`
    /// every sample reached whose distance is below the reach (inside B at any depth: a mesh
    /// query is bounded on both sides of the surface, so the bound is `FULL_FAR`), expanding
    /// from each. The reach starts at `reach` and is lowered to the skin beyond each sample
    /// pushed (the list's own criterion; samples pushed before it fell are left for the caller
    /// to drop). Returns the smallest distance of the samples reached but not pushed.
    pub(super) fn fill(
        &self,
        nb: &[Vec<u32>],
        st: &SampleTarget,
        rel: &Pose,
        cache: &mut SearchCache,
        reach: f64,
        next: &mut Vec<(u32, u32, f64)>,
    ) -> f64 {
        let SampleTarget {
            samples,
            target,
            com,
        } = *st;
        // `seen` is all false between fills (each fill clears what it set, listed in `visited`)
        if cache.seen.len() != samples.len() {
            cache.seen.clear();
            cache.seen.resize(samples.len(), false);
        }
        let mut queue = std::mem::take(&mut cache.queue);
        let mut visited = std::mem::take(&mut cache.visited);
        queue.clear();
        visited.clear();
        queue.extend(cache.candidates.iter().map(|&(i, h, _)| (i, Some(h))));
        for &(i, _) in &queue {
            cache.seen[i as usize] = true;
            visited.push(i);
        }
        let mut beyond = f64::INFINITY;
        // the list holds the samples within the skin beyond the nearest one, so once a sample
        // is listed the reach need not exceed the skin beyond it: after a long move (the
        // touch-down's first step, a hovering contact closing in) the fill does not measure
        // every sample within the old, far reach
        let mut reach = reach;
        if self.island_guard && cache.fill_sd.len() != samples.len() {
            cache.fill_sd.clear();
            cache.fill_sd.resize(samples.len(), FULL_FAR);
        }
        while let Some((i, hint)) = queue.pop() {
            let y = rel.apply(&samples[i as usize]) + com;
            let q = target.query_near(&y, FULL_FAR, hint, false);
            if self.island_guard {
                cache.fill_sd[i as usize] = q.as_ref().map_or(FULL_FAR, |q| q.sd);
            }
            match q {
                Some(q) if q.sd < reach => {
                    reach = reach.min(self.reach_beyond(q.sd));
                    next.push((i, q.face, q.sd));
                    for &j in &nb[i as usize] {
                        if !cache.seen[j as usize] {
                            cache.seen[j as usize] = true;
                            visited.push(j);
                            queue.push((j, Some(q.face)));
                        }
                    }
                }
                Some(q) => beyond = beyond.min(q.sd),
                None => {}
            }
        }
        for &i in &visited {
            cache.seen[i as usize] = false;
        }
        cache.queue = queue;
        cache.visited = visited;
        beyond
    }

    /// Rebuilds the candidate list at `rel`: by flood fill from the previous list where there
    /// is one, else by the full search over the clusters (keeping their carried bounds while
    /// the list stays empty); sets the list's reference pose, margin, reach and bounds.
    pub(super) fn refresh(&self, st: &SampleTarget, rel: &Pose, cache: &mut SearchCache) {
        let SampleTarget {
            samples,
            target,
            com,
        } = *st;
        let mut reach = if cache.reach > 0.0 {
            cache.reach
        } else {
            self.skin
        };
        let mut next = std::mem::take(&mut cache.spare);
        next.clear();
        if let (Some(nb), false) = (&self.neighbours, cache.candidates.is_empty()) {
            let beyond = self.fill(nb, st, rel, cache, reach, &mut next);
            if next.is_empty() && beyond <= HOVER {
                // every listed sample moved beyond the reach (a contact lifting off faster
                // than the list follows): fill again to the skin beyond the nearest of them
                reach = self.reach_beyond(beyond);
                self.fill(nb, st, rel, cache, reach, &mut next);
            }
            if self.island_guard && !next.is_empty() {
                self.guard_islands(st, rel, cache, reach, &mut next);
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
            cache.guard.clear();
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
                lbs.push(self.scan_cluster(k, st, rel, cache, &mut recent, &mut next));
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
        super::order_by_sample(&mut next, samples.len(), cache);
        // the list's nearest sample is the nearest of all when no other can be nearer
        let nearest = next.iter().map(|c| c.2).fold(f64::INFINITY, f64::min);
        cache.nearest = if nearest <= margin { nearest } else { f64::NAN };
        cache.near.clear();
        cache.near.extend(
            next.iter()
                .map(|c| super::NearSlack::measured(self, target, c.1, c.2)),
        );
        cache.ub.clear();
        cache
            .ub
            .extend(next.iter().zip(&cache.near).map(|(c, nr)| -c.2 + nr.slack));
        cache.lb_max = next
            .iter()
            .zip(&cache.near)
            .map(|(c, nr)| -c.2 - nr.slack)
            .fold(f64::NEG_INFINITY, f64::max);
        cache.spare = std::mem::replace(&mut cache.candidates, next);
        cache.reference = Some(*rel);
        cache.last_eval = Some(*rel);
        cache.margin = margin;
    }

    /// The island guard ([`SampleSearch::with_island_guard`]) after a flood fill at `rel`
    /// that listed `next` within `reach`: every cluster whose carried bound may have fallen
    /// below the reach has its members the fill did not visit (`cache.visited`) measured, those
    /// within the reach listed; each cluster's bound is renewed from its members' distances
    /// (the fill's for those it visited).
    pub(super) fn guard_islands(
        &self,
        st: &SampleTarget,
        rel: &Pose,
        cache: &mut SearchCache,
        reach: f64,
        next: &mut Vec<(u32, u32, f64)>,
    ) {
        let SampleTarget { target, com, .. } = *st;
        if cache.guard.len() != self.clusters.len() {
            cache.guard = vec![(f64::NEG_INFINITY, *rel); self.clusters.len()];
        }
        if cache.cluster_hints.len() != self.clusters.len() {
            cache.cluster_hints = vec![u32::MAX; self.clusters.len()];
        }
        for &i in &cache.visited {
            cache.seen[i as usize] = true;
        }
        let mut recent = u32::MAX;
        for (k, ((radius, _), centre)) in self.clusters.iter().zip(&self.centres).enumerate() {
            let (lb, pose) = cache.guard[k];
            if carried(lb, &super::move_since(rel, &pose), centre, *radius) >= reach {
                continue;
            }
            // the centre first: every member lies within the radius of it
            let c = rel.apply(centre) + com;
            let far = radius + reach;
            let outside = target.distance_lower_bound(&c);
            if outside > far {
                cache.guard[k] = (outside - radius, *rel);
                continue;
            }
            let hint = &mut cache.cluster_hints[k];
            match measure_centre(target, &c, far, hint, &mut recent) {
                Some(qc) if qc.sd - radius >= reach => cache.guard[k] = (qc.sd - radius, *rel),
                Some(qc) => self.guard_members(st, rel, cache, k, reach, Some(qc.face), next),
                // no surface within `far`, outside the target's box: every member is the reach
                // away or more
                None if outside > 0.0 => cache.guard[k] = (reach, *rel),
                // perhaps inside, deeper than that: member by member
                None => self.guard_members(st, rel, cache, k, reach, None, next),
            }
        }
        for &i in &cache.visited {
            cache.seen[i as usize] = false;
        }
    }

    /// The island guard's measurement of cluster `k`'s members (see
    /// [`SampleSearch::guard_islands`]): the unvisited ones within `reach` are listed, the
    /// cluster's bound renewed.
    #[allow(clippy::too_many_arguments)]
    fn guard_members(
        &self,
        st: &SampleTarget,
        rel: &Pose,
        cache: &mut SearchCache,
        k: usize,
        reach: f64,
        hint: Option<u32>,
        next: &mut Vec<(u32, u32, f64)>,
    ) {
        let SampleTarget {
            samples,
            target,
            com,
        } = *st;
        let mut lb = FULL_FAR;
        let mut hint = hint;
        for &i in &self.clusters[k].1 {
            let d = if cache.seen[i as usize] {
                cache.fill_sd[i as usize]
            } else {
                let y = rel.apply(&samples[i as usize]) + com;
                match target.query_near(&y, FULL_FAR, hint, false) {
                    Some(q) => {
                        hint = Some(q.face);
                        if q.sd < reach {
                            next.push((i, q.face, q.sd));
                        }
                        q.sd
                    }
                    None => FULL_FAR,
                }
            };
            lb = lb.min(d);
        }
        cache.guard[k] = (lb, *rel);
    }

    /// Searches cluster `k` at `rel`: pushes its samples within the skin to `next`, leaves a
    /// lower bound of each other sample's signed distance in `sample_lb` and returns their
    /// smallest (the members' own distances are measured out to `FULL_FAR`; a cluster farther
    /// away gives its members' bounds from the centre's distance and their offsets from it).
    /// Walks start where the cluster's centre was nearest last time, or else from the last
    /// cluster's answer (`recent`; a hierarchy search out to radius + `FULL_FAR` costs tens of
    /// walks).
    /// (`cache`: its cluster hints and per-sample bounds are updated.)
    pub(super) fn scan_cluster(
        &self,
        k: usize,
        st: &SampleTarget,
        rel: &Pose,
        cache: &mut SearchCache,
        recent: &mut u32,
        next: &mut Vec<(u32, u32, f64)>,
    ) -> f64 {
        let SampleTarget {
            samples,
            target,
            com,
        } = *st;
        let SearchCache {
            cluster_hints: hints,
            sample_lb,
            ..
        } = cache;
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
        let Some(qc) = measure_centre(target, &c, radius + FULL_FAR, &mut hints[k], recent) else {
            return from_centre(radius + FULL_FAR, sample_lb);
        };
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
    pub(super) fn recheck_clusters(
        &self,
        st: &SampleTarget,
        rel: &Pose,
        cache: &mut SearchCache,
    ) -> bool {
        let SampleTarget {
            samples,
            target,
            com,
        } = *st;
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
                // (a NaN bound may be near)
                near |= b < half || b.is_nan();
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
}

/// Measures a cluster's centre `c` (the target's frame) out to `reach` (flat distance),
/// walking from `hint` — the face the cluster's last measurement ended on — or else from
/// `recent`, the last cluster's answer. A centre with no surface near still leaves the face its
/// walk ended on as the cluster's hint (its next search walks from there, not from another
/// cluster's answer); an answer's face becomes both hints.
pub(super) fn measure_centre(
    target: &Target,
    c: &Vec3,
    reach: f64,
    hint: &mut u32,
    recent: &mut u32,
) -> Option<SdQuery> {
    let from = if *hint != u32::MAX { *hint } else { *recent };
    let (qc, end) = target.query_near_ending(c, reach, (from != u32::MAX).then_some(from), false);
    if let Some(f) = end {
        *hint = f;
    }
    let qc = qc?;
    *hint = qc.face;
    *recent = qc.face;
    Some(qc)
}
