//! Candidate search for sampled contacts: which samples of body A can touch target B.
//!
//! A candidate list (samples within `skin` of B at a reference relative pose) stays exact
//! until some sample may have moved `skin/2` relative to B, bounded by `‖ΔR‖_F r_max + |Δt|`;
//! it is then rebuilt, culling whole clusters of samples first. Results never depend on when
//! the list was built: every candidate is evaluated exactly, and a non-candidate is provably
//! outside B.

use crate::geometry::target::Target;
use crate::math::{Mat3, Vec3};
use crate::mech::Pose;
use std::sync::Mutex;

#[derive(Debug, Default, Clone)]
struct Cache {
    reference: Option<Pose>,
    candidates: Vec<(u32, u32)>,
}

/// A penetrating sample.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Sample index.
    pub idx: u32,
    /// Penetration depth (m, > 0).
    pub depth: f64,
    /// Target's outward normal (world).
    pub n: Vec3,
    /// Hessian of the target's signed distance (world, 1/m).
    pub h: Mat3,
}

/// Candidate search state for one sampled contact.
#[derive(Debug)]
pub struct SampleSearch {
    /// Skin (m).
    pub skin: f64,
    /// Use the target's smooth signed distance.
    pub smooth: bool,
    clusters: Vec<(Vec3, f64, Vec<u32>)>,
    r_max: f64,
    cache: Mutex<Cache>,
}

impl Clone for SampleSearch {
    fn clone(&self) -> Self {
        SampleSearch {
            skin: self.skin,
            smooth: self.smooth,
            clusters: self.clusters.clone(),
            r_max: self.r_max,
            cache: Mutex::new(Cache::default()),
        }
    }
}

impl SampleSearch {
    /// Prepares the search for the given samples (COM-relative coordinates of A).
    pub fn new(samples: &[Vec3], skin: f64, smooth: bool) -> SampleSearch {
        SampleSearch {
            skin,
            smooth,
            clusters: cluster(samples, 3e-3),
            r_max: samples.iter().map(|s| s.norm()).fold(0.0, f64::max),
            cache: Mutex::new(Cache::default()),
        }
    }

    /// Forgets the candidate list.
    pub fn reset(&self) {
        *self.cache.lock().unwrap_or_else(|e| e.into_inner()) = Cache::default();
    }

    fn refresh(&self, samples: &[Vec3], target: &Target, com: &Vec3, rel: &Pose, cache: &mut Cache) {
        cache.candidates.clear();
        for (centre, radius, members) in &self.clusters {
            let c = rel.apply(centre) + com;
            if target.distance_lower_bound(&c) > radius + self.skin {
                continue;
            }
            if target.query(&c, radius + self.skin, None, false).is_none() {
                continue;
            }
            for &i in members {
                let y = rel.apply(&samples[i as usize]) + com;
                if let Some(q) = target.query(&y, self.skin, None, false) {
                    cache.candidates.push((i, q.face));
                }
            }
        }
        cache.candidates.sort_unstable();
        cache.reference = Some(*rel);
    }

    /// Penetrating samples at relative pose `rel` (B-from-A, COM frames); `rb` is B's world
    /// rotation, used to express normals and Hessians in world axes. `com` is B's centre of
    /// mass in its geometry frame.
    pub fn hits(&self, samples: &[Vec3], target: &Target, com: &Vec3, rel: &Pose, rb: &Mat3) -> Vec<Hit> {
        let mut cache = self.cache.lock().unwrap_or_else(|e| e.into_inner());
        let stale = match &cache.reference {
            None => true,
            Some(r0) => (rel.r - r0.r).norm() * self.r_max + (rel.p - r0.p).norm() > 0.5 * self.skin,
        };
        if stale {
            self.refresh(samples, target, com, rel, &mut cache);
        }
        let mut hits = Vec::new();
        for (i, hint) in cache.candidates.iter_mut() {
            let y = rel.apply(&samples[*i as usize]) + com;
            if let Some(q) = target.query(&y, self.skin, Some(*hint), self.smooth) {
                *hint = q.face;
                if q.sd < 0.0 {
                    hits.push(Hit { idx: *i, depth: -q.sd, n: rb * q.normal, h: rb * q.hessian * rb.transpose() });
                }
            }
        }
        hits
    }
}

/// Groups points into grid cells of `size` (m): (centre, radius, members).
fn cluster(points: &[Vec3], size: f64) -> Vec<(Vec3, f64, Vec<u32>)> {
    let mut map: std::collections::BTreeMap<[i64; 3], Vec<u32>> = std::collections::BTreeMap::new();
    for (i, p) in points.iter().enumerate() {
        let key = [(p.x / size).floor() as i64, (p.y / size).floor() as i64, (p.z / size).floor() as i64];
        map.entry(key).or_default().push(i as u32);
    }
    map.into_values()
        .map(|m| {
            let c = m.iter().map(|&i| points[i as usize]).sum::<Vec3>() / m.len() as f64;
            let r = m.iter().map(|&i| (points[i as usize] - c).norm()).fold(0.0, f64::max);
            (c, r, m)
        })
        .collect()
}
