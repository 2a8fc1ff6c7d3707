//! Walking a mesh from the last answer's face to the new closest face, across the faces that
//! meet at less than the crease angle (and, for a point inside, on to the nearest plane of the
//! faces around), before falling back to the hierarchy ([`MeshSdf::query_walk`]).

use super::{Feature, MeshSdf, SdQuery};
use crate::math::{Mat3, Vec3};

/// Longest walk before falling back to the hierarchy: a step costs about 1/50 of a hierarchy
/// search, and after a millimetre jump (an assembly's touch-down) walks of 30–100 faces are
/// common (24 sent ≈ 1000 queries per model build to the hierarchy).
pub(super) const WALK_STEPS: usize = 128;

/// One face's data for walking and for the smooth distance, packed together (a walk step
/// reads one record): b_k(p) = g_k·p + o_k, d_flat = n·p − d_n, (p − v_k)·n_k = n_k·p − d_k.
#[derive(Debug, Clone, Copy)]
pub(super) struct FaceWalk {
    pub(super) g: [Vec3; 3],
    pub(super) o: [f64; 3],
    pub(super) n: Vec3,
    pub(super) dn: f64,
    pub(super) cn: [Vec3; 3],
    pub(super) dc: [f64; 3],
}

impl FaceWalk {
    #[inline]
    pub(super) fn bary(&self, p: &Vec3) -> [f64; 3] {
        [
            self.g[0].dot(p) + self.o[0],
            self.g[1].dot(p) + self.o[1],
            self.g[2].dot(p) + self.o[2],
        ]
    }
}

impl MeshSdf {
    /// The walk of [`MeshSdf::query_walk`], leaving the face it ended on in `end`.
    #[inline(always)]
    pub(super) fn walk(
        &self,
        p: &Vec3,
        max_dist: f64,
        hint: u32,
        smooth: bool,
        end: &mut u32,
    ) -> Option<SdQuery> {
        let mut f = hint as usize;
        if f >= self.mesh.faces.len() {
            let q = self.query(p, max_dist, None, smooth);
            if let Some(q) = &q {
                *end = q.face;
            }
            return q;
        }
        let mut prev = usize::MAX;
        for _ in 0..WALK_STEPS {
            let fw = &self.walk[f];
            let b = fw.bary(p);
            let (kmin, bmin) = if b[0] <= b[1] && b[0] <= b[2] {
                (0, b[0])
            } else if b[1] <= b[2] {
                (1, b[1])
            } else {
                (2, b[2])
            };
            if bmin >= 0.0 {
                let d_flat = fw.n.dot(p) - fw.dn;
                *end = f as u32;
                if d_flat.abs() > max_dist {
                    // this face is too far, which does not make every face so (a fan's
                    // plane, seen from just inside the surface it closes): the hierarchy
                    // decides
                    break;
                }
                if d_flat >= 0.0 {
                    return Some(self.face_interior(p, f as u32, &b, d_flat, smooth));
                }
                // inside, the nearest point lies on the nearest of the planes around (seen from
                // inside, a convex edge puts the neighbour's plane nearer than this face's,
                // though the point projects into this one)
                let (g, d_g) = self.nearest_plane_inside(p, f, d_flat);
                let b = self.walk[g].bary(p);
                *end = g as u32;
                if b.iter().all(|&x| x >= 0.0) {
                    return Some(self.face_interior(p, g as u32, &b, d_g, smooth));
                }
                // not where a convex region would put it: the hierarchy decides
                break;
            }
            // leave across the edge opposite the most negative coordinate: edge (k+1 → k+2)
            let edge = (kmin + 1) % 3;
            let next = self.smooth_neighbour[f][edge];
            if next == u32::MAX {
                break;
            }
            if next as usize == prev {
                // between two faces whose projections both exclude the point: a convex edge
                let (closest, feature) = self.closest_on_face(f, p);
                *end = f as u32;
                if (p - closest).norm() > max_dist {
                    break;
                }
                if feature != Feature::Face {
                    return Some(self.evaluate(p, f as u32, closest, feature, smooth));
                }
                break;
            }
            prev = f;
            f = next as usize;
        }
        *end = f as u32;
        let q = self.query(p, max_dist, Some(f as u32), smooth);
        if let Some(q) = &q {
            *end = q.face;
        }
        q
    }

    /// From face `f`, at whose plane `p` lies `d` inside (d < 0), the face reached by stepping
    /// to the convex edge neighbour whose plane `p` is nearest inside of, while one is nearer
    /// (across a flat or reflex edge the neighbour's plane passes nearer only beyond the
    /// neighbour: the other half of a twisted quad, whose projection falls outside it): on a
    /// convex region the face nearest the point from inside (a plane nearer by no more than
    /// the mesh's zero distance does not count). Returns it and the distance.
    #[inline]
    fn nearest_plane_inside(&self, p: &Vec3, mut f: usize, mut d: f64) -> (usize, f64) {
        for _ in 0..WALK_STEPS {
            let mut best = (f, d);
            for &g in &self.convex_neighbour[f] {
                if g == u32::MAX {
                    continue;
                }
                let fw = &self.walk[g as usize];
                let d_g = fw.n.dot(p) - fw.dn;
                // a plane nearer only by rounding (the other half of a flat quad) is no step
                if d_g < 0.0 && d_g > best.1 + self.zero_distance {
                    best = (g as usize, d_g);
                }
            }
            if best.0 == f {
                break;
            }
            (f, d) = best;
        }
        (f, d)
    }

    /// The (smooth) signed distance of a point whose projection falls inside face `f`, with
    /// its barycentric coordinates `b` and flat distance `d_flat` (see the module doc).
    #[inline]
    pub(super) fn face_interior(
        &self,
        p: &Vec3,
        face: u32,
        b: &[f64; 3],
        d_flat: f64,
        smooth: bool,
    ) -> SdQuery {
        let fw = &self.walk[face as usize];
        let closest = p - d_flat * fw.n;
        if !smooth {
            return SdQuery {
                sd: d_flat,
                normal: fw.n,
                hessian: Mat3::zeros(),
                closest,
                flat: d_flat,
                face,
                feature: Feature::Face,
            };
        }
        let mut d_tan = 0.0;
        let mut grad = fw.n;
        for (k, bk) in b.iter().enumerate() {
            let hk = fw.cn[k].dot(p) - fw.dc[k];
            d_tan += bk * hk;
            grad += *bk * fw.cn[k] + hk * fw.g[k];
        }
        SdQuery {
            sd: 0.5 * (d_flat + d_tan),
            normal: 0.5 * grad,
            hessian: self.face_hessians[face as usize],
            closest,
            flat: d_flat,
            face,
            feature: Feature::Face,
        }
    }
}
