//! Finding a sampled Hertz contact's penetration peaks: the nodes' depths (walked from the
//! last answers), the discrete maxima among the candidate search's nodes, and a projected
//! Newton ascent on the interpolated depth ĝ from each (see [`super`] for the law).

use super::HertzContact;
use crate::geometry::height_grid::WIDTH;
use crate::geometry::search::{Hit, HitFilter, SearchCache};
use crate::math::{Mat3, Vec3};
use crate::mech::Pose;
use smallvec::SmallVec;

pub(super) type Peaks = SmallVec<[Peak; 2]>;

/// Depths beyond this (m) are not resolved: a node farther than `FAR` outside the target
/// counts as `−FAR`.
pub(super) const FAR: f64 = 10e-3;

/// Smooth-maximum temperature over the local maxima (m): δ = τ ln(1 + Σ_k (exp(δ_k/τ) − 1)).
pub(super) const TAU: f64 = 0.5e-6;

/// Peaks shallower than the deepest by more than this carry a weight below e⁻⁴⁰: ignored.
pub(super) const WINDOW: f64 = 40.0 * TAU;

/// Nodes this far outside the target still seed the search (m): between nodes the surface can
/// dip below the nodes by up to h²/8R (6 µm for a 1 mm grid on a 20 mm radius), so a contact
/// can penetrate while no node does.
pub(super) const MARGIN: f64 = 20e-6;

/// A node's depth: g = −sd, the target's outward normal and the signed distance's Hessian
/// (target geometry frame).
#[derive(Debug, Clone, Copy)]
pub(super) struct NodeDepth {
    pub(super) g: f64,
    pub(super) n: Vec3,
    pub(super) h: Mat3,
}

/// A [`HertzContact`]'s per-run state (in the run's [`crate::mech::Workspace`]): the candidate
/// search's lists, the last peaks, walk hints and the per-evaluation depth memo.
#[derive(Debug, Default)]
pub(super) struct PeakState {
    /// The candidate search's lists and bounds.
    pub(super) search: SearchCache,
    /// The maximisers of the last evaluation (node units).
    pub(super) peaks: Vec<[f64; 2]>,
    /// Per node: the target triangle that answered last (walk hint), u32::MAX if none.
    pub(super) hints: Vec<u32>,
    /// Per node: the evaluation (`stamp`) whose depth `memo` and `g` hold.
    pub(super) seen: Vec<u32>,
    pub(super) memo: Vec<Option<NodeDepth>>,
    /// Per node: the depth g (−`FAR` for none), as `memo`.
    pub(super) g: Vec<f64>,
    pub(super) stamp: u32,
    /// Scratch, kept to avoid allocating per evaluation.
    pub(super) hits: Vec<Hit>,
    pub(super) seeds: Vec<[f64; 2]>,
}

/// The deepest point of the interpolated depth field.
pub(super) struct Peak {
    /// The maximiser (node units).
    pub(super) s: [f64; 2],
    /// δ (m; negative: the clearance).
    pub(super) delta: f64,
    pub(super) stencil: crate::geometry::height_grid::Stencil,
    /// Axes free to move (not held at the grid's border by an outward gradient).
    pub(super) free: [bool; 2],
}

impl HertzContact {
    /// Depth of node `k` at relative pose `rel` (B-from-A), walking from its hint.
    pub(super) fn depth(&self, k: usize, rel: &Pose, hints: &mut [u32]) -> Option<NodeDepth> {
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
    pub(super) fn peaks(&self, rel: &Pose, st: &mut PeakState) -> Peaks {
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
            &self.sample_target(),
            rel,
            &Mat3::identity(),
            HitFilter {
                window: Some(WINDOW),
                min_depth: -MARGIN,
            },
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
    pub(super) fn interpolate(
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
    pub(super) fn ascend(&self, mut s: [f64; 2], depth: &mut impl FnMut(usize) -> f64) -> Peak {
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
