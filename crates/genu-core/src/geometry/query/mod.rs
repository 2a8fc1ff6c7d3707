//! Spatial queries on a closed triangle mesh: a bounding-volume hierarchy over the triangles,
//! exact closest point (face, edge or vertex), the sign from angle-weighted pseudo-normals
//! (Bærentzen & Aanæs 2005), and a second-order *smooth* signed distance.
//!
//! **Smooth signed distance.** A faceted mesh of a curved surface lies inside it by up to the
//! facet sagitta s²/(8R) (≈ 1.4 µm for 0.5 mm facets on a 22 mm radius) — comparable with the
//! 16–50 µm contact penetrations of a knee. For a point whose closest feature is a face
//! interior, [`MeshSdf::query`] with `smooth = true` returns
//!
//! ```text
//!     d = ½ (d_flat + d_tan),   d_flat = n_f·(p − v₀),   d_tan = Σ_k b_k (p − v_k)·n_k
//! ```
//!
//! with b_k the barycentric coordinates of p's projection and n_k the crease-aware vertex
//! normals. For a quadratic surface through the vertices the flat interpolant errs by
//! +Σ b_k|x − v_k|²/(2R) and the tangent-plane average by exactly the opposite amount, so d
//! is exact to second order. Its gradient and (constant per face) Hessian
//! `½ Σ_k (n_k ∇b_kᵀ + ∇b_k n_kᵀ)` are returned for the contact Jacobians. Edge and vertex
//! features where no crease meets continue the same formula with the exact distance to the
//! feature as d_flat and the closest point's weights, (1 − s, s) along an edge of parameter s
//! and 1 at a vertex:
//!
//! ```text
//!     edge:    d = ½ (±|p − x| + (1 − s) h_a + s h_b),   s = (p − v_a)·e/|e|²
//!     vertex:  d = ½ (±|p − v| + h_v),                    h_k = (p − v_k)·n_k
//! ```
//!
//! so the smooth distance is continuous where the closest feature passes from a face to an
//! edge or a vertex — it stepped there by the smooth correction (up to micrometres, a force
//! jump Newton cannot cross) while these features used the exact distance. The edge's Hessian
//! adds `½ (∇s Δnᵀ + Δn ∇sᵀ)` (Δn = n_b − n_a) to half the exact one, `(I − uuᵀ − êêᵀ)/d`
//! times the sign; the vertex's is half of `(I − uuᵀ)/d` times the sign.
//!
//! A vertex where a crease meets, or on an open surface's rim, is not smooth: there the
//! distance is the exact one, and the correction fades out towards it. Its corners take their
//! face's own normal as n_k (so h_k = d_flat over the face), and on an edge with one such end
//! h at that end is the exact distance ±|p − x| itself; an edge with two, and such a vertex,
//! take the exact distance. The smooth distance is then continuous there too (on a faceted
//! cap's rim it stepped by the correction, ≈ 20 µm on 2.3 mm facets, and on a CAD femoral
//! component's coarse facets by up to 17 µm).
//! Each query also reports the flat distance, and [`MeshSdf::smooth_slack`] bounds how far the
//! two differ (the smooth one can still step where the closest face changes to another face
//! not beside it, by up to that much).

mod bvh;
mod smooth;
mod walk;

use crate::geometry::mesh::{EdgeTable, TriMesh};
use crate::math::{Mat3, Vec3};
use bvh::{box_dist2, build_bvh, per_face, Node, TWO_THREADS};
use walk::FaceWalk;

/// The radius (m) within which [`MeshSdf::near_slack`] bounds the smooth distance's slack by
/// the faces near a given one.
pub const SLACK_NEAR: f64 = 2e-3;

/// Which feature of a triangle is closest to a query point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// The interior of the triangle.
    Face,
    /// Edge k, from corner k to corner (k+1)%3.
    Edge(u8),
    /// Corner k.
    Vertex(u8),
}

/// Result of a signed-distance query.
#[derive(Debug, Clone, Copy)]
pub struct SdQuery {
    /// Signed distance (m), negative inside.
    pub sd: f64,
    /// Gradient of the signed distance: the outward normal at the closest point (unit for the
    /// exact distance; for the smooth distance within O(s²/R²) of unit).
    pub normal: Vec3,
    /// Hessian of the signed distance (1/m), symmetric.
    pub hessian: Mat3,
    /// Closest point on the mesh (m).
    pub closest: Vec3,
    /// The flat signed distance (to the faceted mesh), which `sd` equals unless smooth.
    pub flat: f64,
    /// Triangle holding the closest point.
    pub face: u32,
    /// Feature of that triangle.
    pub feature: Feature,
}

/// A closed mesh prepared for closest-point and signed-distance queries.
#[derive(Debug, Clone)]
pub struct MeshSdf {
    mesh: TriMesh,
    face_normals: Vec<Vec3>,
    /// Per face and corner: vertex normal averaged over the faces within the crease angle.
    corner_normals: Vec<[Vec3; 3]>,
    /// Per face: the smooth distance's (constant) Hessian, ½ Σ_k (n_k ∇b_kᵀ + ∇b_k n_kᵀ).
    face_hessians: Vec<Mat3>,
    /// Per face and edge k: pseudo-normal (sum of the two adjacent face normals).
    edge_normals: Vec<[Vec3; 3]>,
    vertex_normals: Vec<Vec3>,
    /// Per face: gradients of the barycentric coordinates (in-plane, 1/m).
    bary_grads: Vec<[Vec3; 3]>,
    /// Per vertex: whether every face around it has the same corner normal there (no crease
    /// meets it) and it is not on an open boundary: its vertex and edge features then take the
    /// smooth distance.
    smooth_vertex: Vec<bool>,
    /// Per face and edge k: the face across it, if the two meet at less than the crease angle
    /// (walks stop at creases and fall back to the hierarchy).
    smooth_neighbour: Vec<[u32; 3]>,
    /// Per face and edge k: the face across it if the edge is convex — the face's far corner
    /// lies below this face's plane — else u32::MAX (a flat or reflex edge, an open boundary):
    /// from inside, only a convex neighbour's plane can hold a nearer point of the surface.
    convex_neighbour: Vec<[u32; 3]>,
    /// Per face, in one record for the walk: the barycentric coordinates as affine functions
    /// of the point and the planes of the flat and tangent-plane distances.
    walk: Vec<FaceWalk>,
    /// Per face: whether it is a sliver ([`SLIVER_ASPECT`]).
    sliver: Vec<bool>,
    /// A distance below which a point is on the closest feature, to rounding: 1e-14 of the
    /// mesh's bounding-box diagonal (m; 1e-15 m on a 10 cm mesh).
    zero_distance: f64,
    nodes: Vec<Node>,
    order: Vec<u32>,
    /// |smooth − flat distance| ≤ slack.0 + slack.1 |flat| over every face's region (m, 1), see
    /// [`MeshSdf::smooth_slack`].
    slack: (f64, f64),
    /// Per face: the same bound over the regions of the faces within [`SLACK_NEAR`] of it
    /// (their bounding boxes; a superset of them), see [`MeshSdf::near_slack`].
    near_slack: Vec<(f64, f64)>,
}

/// The largest |Σ_{j<k} b_j b_k e_jk| over a triangle (barycentric b ≥ 0, Σ b = 1; e = [e01,
/// e12, e20]): at an edge's midpoint (|e_jk|/4) or at the stationary point inside, where
/// ∂q/∂b_k is the same for all k.
fn quadratic_max(e: [f64; 3]) -> f64 {
    let [e01, e12, e20] = e;
    let mut best = e.iter().map(|x| x.abs() / 4.0).fold(0.0, f64::max);
    // e01 b1 + e20 b2 = e01 b0 + e12 b2 = e12 b1 + e20 b0 (= μ), b0 + b1 + b2 = 1
    let m = nalgebra::Matrix4::new(
        0.0, e01, e20, -1.0, e01, 0.0, e12, -1.0, e20, e12, 0.0, -1.0, 1.0, 1.0, 1.0, 0.0,
    );
    if let Some(x) = m.lu().solve(&nalgebra::Vector4::new(0.0, 0.0, 0.0, 1.0)) {
        let b = [x[0], x[1], x[2]];
        if b.iter().all(|v| v.is_finite() && *v >= 0.0) {
            best = best.max((e01 * b[0] * b[1] + e12 * b[1] * b[2] + e20 * b[2] * b[0]).abs());
        }
    }
    best
}

pub(super) fn closest_on_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> (Vec3, Feature) {
    // Ericson, Real-Time Collision Detection §5.1.5
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (*a, Feature::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (*b, Feature::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + v * ab, Feature::Edge(0));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (*c, Feature::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + w * ac, Feature::Edge(2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + w * (c - b), Feature::Edge(1));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Feature::Face)
}

/// The longest edge's square over twice the area beyond which a triangle is a sliver:
/// [`closest_on_triangle`]'s region tests difference products of edge projections, which
/// cancel on a triangle that thin (an altitude 10⁵ times shorter than its longest edge put the
/// closest point 12 % too far), so such faces take [`closest_on_sliver`].
const SLIVER_ASPECT: f64 = 1e3;

/// Whether the triangle `abc` is a sliver (see [`SLIVER_ASPECT`]).
fn is_sliver(a: &Vec3, b: &Vec3, c: &Vec3) -> bool {
    let longest2 = (b - a)
        .norm_squared()
        .max((c - b).norm_squared())
        .max((a - c).norm_squared());
    // a NaN corner counts as a sliver (the robust routine)
    let twice_area = (b - a).cross(&(c - a)).norm();
    longest2.is_nan() || twice_area.is_nan() || longest2 > SLIVER_ASPECT * twice_area
}

/// The closest point of the triangle `abc` to `p`, for a sliver: the nearest of the three
/// edges' closest points (each a clamped projection onto its segment), or the projection onto
/// the plane where it falls inside (edge functions against the normal taken at the corner
/// opposite the longest edge, the best-conditioned cross product). Features as in
/// [`closest_on_triangle`].
pub(super) fn closest_on_sliver(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> (Vec3, Feature) {
    let v = [a, b, c];
    let mut best = (f64::INFINITY, *a, Feature::Vertex(0));
    for k in 0..3 {
        let (u, w) = (v[k], v[(k + 1) % 3]);
        let d = w - u;
        let len2 = d.norm_squared();
        let t = if len2 > 0.0 {
            ((p - u).dot(&d) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (q, f) = match t {
            0.0 => (*u, Feature::Vertex(k as u8)),
            1.0 => (*w, Feature::Vertex(((k + 1) % 3) as u8)),
            t => (u + d * t, Feature::Edge(k as u8)),
        };
        let d2 = (p - q).norm_squared();
        if d2 < best.0 {
            best = (d2, q, f);
        }
    }
    // the corner opposite the longest edge
    let opposite = (0..3)
        .max_by(|&i, &j| {
            let len = |k: usize| (v[(k + 1) % 3] - v[(k + 2) % 3]).norm_squared();
            len(i).total_cmp(&len(j))
        })
        .unwrap_or(0);
    let o = v[opposite];
    let n = (v[(opposite + 1) % 3] - o).cross(&(v[(opposite + 2) % 3] - o));
    if n.norm_squared() > 0.0 {
        let n = n.normalize();
        let q = p - n * (p - o).dot(&n);
        let inside = (0..3).all(|k| {
            let (u, w) = (v[k], v[(k + 1) % 3]);
            (w - u).cross(&(q - u)).dot(&n) >= 0.0
        });
        if inside && (p - q).norm_squared() <= best.0 {
            return (q, Feature::Face);
        }
    }
    (best.1, best.2)
}

impl MeshSdf {
    /// The closest point of face `f` to `p` and its feature ([`closest_on_triangle`], or
    /// [`closest_on_sliver`] for a sliver).
    #[inline]
    pub(super) fn closest_on_face(&self, f: usize, p: &Vec3) -> (Vec3, Feature) {
        let [a, b, c] = self.mesh.tri(f);
        if self.sliver[f] {
            closest_on_sliver(p, &a, &b, &c)
        } else {
            closest_on_triangle(p, &a, &b, &c)
        }
    }

    /// Prepares a closed mesh (check it with [`TriMesh::check_closed`] first).
    /// `crease_deg`: adjacent faces meeting at more than this angle do not share vertex normals.
    pub fn new(mesh: TriMesh, crease_deg: f64) -> MeshSdf {
        Self::with_edges(mesh, crease_deg, None)
    }

    /// As [`MeshSdf::new`], with the mesh's edge table if it is built already (it depends on
    /// the faces only).
    pub fn with_edges(mesh: TriMesh, crease_deg: f64, edges: Option<&EdgeTable>) -> MeshSdf {
        let cos_crease = crease_deg.to_radians().cos();
        // the hierarchy needs only the mesh: for a large mesh it is built on a second thread
        // while this one makes the normals and, unless given, the edge table (about even; the
        // results do not depend on it)
        let table = |m: &TriMesh| {
            edges.map_or_else(
                || std::borrow::Cow::Owned(EdgeTable::new(&m.faces)),
                std::borrow::Cow::Borrowed,
            )
        };
        let (normals, (edges, (nodes, order))) = if mesh.faces.len() >= TWO_THREADS {
            std::thread::scope(|s| {
                let h = s.spawn(|| build_bvh(&mesh));
                let n = Self::normals(&mesh, cos_crease);
                let e = table(&mesh);
                (
                    n,
                    (e, h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))),
                )
            })
        } else {
            (
                Self::normals(&mesh, cos_crease),
                (table(&mesh), build_bvh(&mesh)),
            )
        };
        let (face_normals, bary_grads, vertex_normals, mut corner_normals) = normals;
        let nf = mesh.faces.len();
        // a vertex is smooth where every face around it has the same corner normal there, and
        // not on an open surface's boundary (beyond it the direction to the closest point is not
        // bounded by the faces' normals, nor the smooth distance by the slack)
        let mut first: Vec<Option<Vec3>> = vec![None; mesh.vertices.len()];
        let mut smooth_vertex = vec![true; mesh.vertices.len()];
        for (i, (f, cn)) in mesh.faces.iter().zip(&corner_normals).enumerate() {
            for (k, (&v, c)) in f.iter().zip(cn).enumerate() {
                match first[v as usize] {
                    None => first[v as usize] = Some(*c),
                    Some(c0) if c0 != *c => smooth_vertex[v as usize] = false,
                    Some(_) => {}
                }
                if edges.across(i, k).is_none() {
                    smooth_vertex[v as usize] = false;
                    smooth_vertex[f[(k + 1) % 3] as usize] = false;
                }
            }
        }
        // a corner at a vertex that is not smooth takes its face's own normal: the faces' smooth
        // correction then fades to nothing towards that vertex and along the edges that meet
        // it, where the distance is (nearly) the exact one, so it does not step there
        for (i, (f, cn)) in mesh.faces.iter().zip(corner_normals.iter_mut()).enumerate() {
            for (k, c) in cn.iter_mut().enumerate() {
                if !smooth_vertex[f[k] as usize] {
                    *c = face_normals[i];
                }
            }
        }
        // the per-face tables: on a large mesh each is made by two threads, half the faces each
        let edge_normals = per_face(nf, |i| {
            [0, 1, 2].map(|k| {
                let other = edges.across(i, k).map(|j| face_normals[j as usize]);
                // back-to-back faces cancel: the edge takes this face's normal
                (face_normals[i] + other.unwrap_or(face_normals[i]))
                    .try_normalize(1e-300)
                    .unwrap_or(face_normals[i])
            })
        });
        let convex_neighbour = per_face(nf, |i| {
            let (f, v) = (mesh.faces[i], mesh.tri(i));
            [0, 1, 2].map(|k| match edges.across(i, k) {
                Some(j) => {
                    // the corner of face j off the shared edge (f[k], f[k+1])
                    let far = mesh.faces[j as usize]
                        .into_iter()
                        .find(|&w| w != f[k] && w != f[(k + 1) % 3]);
                    match far {
                        Some(w)
                            if (mesh.vertices[w as usize] - v[k]).dot(&face_normals[i]) < 0.0 =>
                        {
                            j
                        }
                        _ => u32::MAX,
                    }
                }
                None => u32::MAX,
            })
        });
        let smooth_neighbour = per_face(nf, |i| {
            [0, 1, 2].map(|k| match edges.across(i, k) {
                Some(j) if face_normals[j as usize].dot(&face_normals[i]) >= cos_crease => j,
                _ => u32::MAX,
            })
        });
        let face_hessians = per_face(nf, |i| {
            let (g, cn) = (&bary_grads[i], &corner_normals[i]);
            let mut hess = Mat3::zeros();
            for k in 0..3 {
                hess += cn[k] * g[k].transpose() + g[k] * cn[k].transpose();
            }
            0.5 * hess
        });
        let walk = per_face(nf, |i| {
            let (v, g, n, cn) = (
                mesh.tri(i),
                bary_grads[i],
                face_normals[i],
                corner_normals[i],
            );
            FaceWalk {
                g,
                o: [0, 1, 2].map(|k| -g[k].dot(&v[(k + 1) % 3])),
                n,
                dn: n.dot(&v[0]),
                cn,
                dc: [0, 1, 2].map(|k| cn[k].dot(&v[k])),
            }
        });
        // |smooth − flat| at p = x + h n_f over face f (x in its plane, barycentric b, the
        // corner normals c_k): ½ |Σ_{j<k} b_j b_k (v_j − v_k)·(c_k − c_j) + h (Σ_k b_k n_f·c_k
        // − 1)| ≤ ½ max_b |…| + ½ |h| max_k (1 − n_f·c_k), and h is the flat distance
        let face_slack = per_face(nf, |i| {
            let (v, n, cn) = (mesh.tri(i), face_normals[i], &corner_normals[i]);
            let e = [(0, 1), (1, 2), (2, 0)].map(|(j, k)| (v[j] - v[k]).dot(&(cn[k] - cn[j])));
            let tilt = cn.iter().map(|c| 1.0 - n.dot(c)).fold(0.0, f64::max);
            (0.5 * quadratic_max(e), 0.5 * tilt)
        });
        let max2 = |a: (f64, f64), b: &(f64, f64)| (a.0.max(b.0), a.1.max(b.1));
        let slack = face_slack.iter().fold((0.0, 0.0), max2);
        let near_slack = near_maxima(&mesh, &face_slack);
        let sliver = (0..nf)
            .map(|i| {
                let [a, b, c] = mesh.tri(i);
                is_sliver(&a, &b, &c)
            })
            .collect();
        let zero_distance = mesh
            .bounding_box()
            .map_or(0.0, |(lo, hi)| 1e-14 * (hi - lo).norm());
        MeshSdf {
            slack,
            near_slack,
            sliver,
            zero_distance,
            smooth_vertex,
            walk,
            smooth_neighbour,
            convex_neighbour,
            mesh,
            face_normals,
            face_hessians,
            corner_normals,
            edge_normals,
            vertex_normals,
            bary_grads,
            nodes,
            order,
        }
    }
}

/// Per face, the largest of `values` (componentwise) over the faces whose bounding boxes come
/// within [`SLACK_NEAR`] of its own — a superset: the faces binned by their boxes into a grid
/// of cells at least `SLACK_NEAR` wide (at most 128 a side), each face taking the maximum over
/// the cells its box grown by `SLACK_NEAR` overlaps.
fn near_maxima(mesh: &TriMesh, values: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let Some((lo, hi)) = mesh.bounding_box() else {
        return Vec::new();
    };
    let extent = hi - lo;
    let cell = SLACK_NEAR.max(extent.max() / 128.0);
    let dims = extent.map(|e| (e / cell).floor() as usize + 1);
    let index = |p: &Vec3| {
        let c = (p - lo).map(|x| (x / cell).floor().max(0.0) as usize);
        [0, 1, 2].map(|k| c[k].min(dims[k] - 1))
    };
    let boxes: Vec<(Vec3, Vec3)> = (0..mesh.faces.len())
        .map(|i| {
            let [a, b, c] = mesh.tri(i);
            (a.inf(&b).inf(&c), a.sup(&b).sup(&c))
        })
        .collect();
    let max2 = |a: (f64, f64), b: (f64, f64)| (a.0.max(b.0), a.1.max(b.1));
    let mut cells = vec![(0.0, 0.0); dims[0] * dims[1] * dims[2]];
    let flat = |i: usize, j: usize, k: usize| (i * dims[1] + j) * dims[2] + k;
    let cells_of = |lo: &Vec3, hi: &Vec3| {
        let (a, b) = (index(lo), index(hi));
        (a[0]..=b[0]).flat_map(move |i| {
            (a[1]..=b[1]).flat_map(move |j| (a[2]..=b[2]).map(move |k| (i, j, k)))
        })
    };
    for ((blo, bhi), v) in boxes.iter().zip(values) {
        for (i, j, k) in cells_of(blo, bhi) {
            let c = &mut cells[flat(i, j, k)];
            *c = max2(*c, *v);
        }
    }
    let r = Vec3::repeat(SLACK_NEAR);
    boxes
        .iter()
        .zip(values)
        .map(|((blo, bhi), v)| {
            cells_of(&(blo - r), &(bhi + r)).fold(*v, |m, (i, j, k)| max2(m, cells[flat(i, j, k)]))
        })
        .collect()
}

impl MeshSdf {
    /// A bound (m) of how far the smooth signed distance (`smooth = true`) can differ from the
    /// flat one at a point whose flat distance is `flat` — about the facets' sagitta (s²/8R for
    /// facets of size s on a radius R), growing slowly with the distance (by half the largest
    /// 1 − cos of a corner normal's tilt from its face's). It holds for edge and vertex features
    /// too: there the direction from the closest point lies within the normals of the faces
    /// around it, which share the feature's corner normals (at a vertex that is not smooth —
    /// a crease's, an open rim's — the correction fades to the exact distance).
    pub fn smooth_slack(&self, flat: f64) -> f64 {
        self.slack.0 + self.slack.1 * flat.abs()
    }

    /// As [`MeshSdf::smooth_slack`], for a point whose closest point lies within
    /// [`SLACK_NEAR`] of face `face` (its bounding box): the bound over the faces there only.
    /// A few coarse facets elsewhere (a CAD surface's long arcs) no longer widen it for the
    /// whole mesh. `face` must be a face index of the mesh.
    pub fn near_slack(&self, face: u32, flat: f64) -> f64 {
        let (a, b) = self.near_slack[face as usize];
        a + b * flat.abs()
    }

    /// The slope of the slack with the distance, over the mesh (the `slack.1` of
    /// [`MeshSdf::smooth_slack`]): a bound carried over a motion e grows by e times it.
    pub fn slack_slope(&self) -> f64 {
        self.slack.1
    }

    /// The mesh.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// Closest triangle to `p` within `max_dist` (m), or `None` if no triangle is that close.
    /// `hint` (a triangle index, e.g. the previous answer) only speeds the search up.
    pub fn closest(
        &self,
        p: &Vec3,
        max_dist: f64,
        hint: Option<u32>,
    ) -> Option<(u32, Vec3, Feature)> {
        let mut best_d2 = max_dist * max_dist;
        let mut best: Option<(u32, Vec3, Feature)> = None;
        if let Some(h) = hint.filter(|&h| (h as usize) < self.mesh.faces.len()) {
            let (q, f) = self.closest_on_face(h as usize, p);
            let d2 = (p - q).norm_squared();
            if d2 <= best_d2 {
                best_d2 = d2;
                best = Some((h, q, f));
            }
        }
        let mut stack = [0usize; 64];
        let mut top = 1;
        stack[0] = 0;
        while top > 0 {
            top -= 1;
            let id = stack[top];
            let node = &self.nodes[id];
            if box_dist2(p, &node.lo, &node.hi) > best_d2 {
                continue;
            }
            if node.count > 0 {
                for &t in &self.order[node.start as usize..(node.start + node.count) as usize] {
                    let (q, f) = self.closest_on_face(t as usize, p);
                    let d2 = (p - q).norm_squared();
                    if d2 < best_d2 || (d2 == best_d2 && best.is_none()) {
                        best_d2 = d2;
                        best = Some((t, q, f));
                    }
                }
            } else {
                let (l, r) = (id + 1, node.start as usize);
                let dl = box_dist2(p, &self.nodes[l].lo, &self.nodes[l].hi);
                let dr = box_dist2(p, &self.nodes[r].lo, &self.nodes[r].hi);
                let (near, far, dfar) = if dl <= dr { (l, r, dr) } else { (r, l, dl) };
                if dfar <= best_d2 {
                    stack[top] = far;
                    top += 1;
                }
                stack[top] = near;
                top += 1;
            }
        }
        best
    }

    /// The signed distance of `p` as measured on face `face` alone: its closest point there
    /// and the law of the module doc at that feature, whichever face is nearest. A query
    /// gives this for the face it finds closest; a brute-force reference picks that face
    /// itself. `face` must be a face index of the mesh.
    pub fn query_face(&self, p: &Vec3, face: u32, smooth: bool) -> SdQuery {
        let (closest, feature) = self.closest_on_face(face as usize, p);
        self.evaluate(p, face, closest, feature, smooth)
    }

    /// Unsigned distance from `p` to the mesh's bounding box (m): a cheap lower bound of the
    /// distance to the mesh.
    pub fn box_distance(&self, p: &Vec3) -> f64 {
        box_dist2(p, &self.nodes[0].lo, &self.nodes[0].hi).sqrt()
    }

    /// Signed distance of `p` if it is within `max_dist` of the surface (see the module doc for
    /// `smooth`). `hint`: a triangle near the expected answer.
    pub fn query(
        &self,
        p: &Vec3,
        max_dist: f64,
        hint: Option<u32>,
        smooth: bool,
    ) -> Option<SdQuery> {
        let (face, closest, feature) = self.closest(p, max_dist, hint)?;
        Some(self.evaluate(p, face, closest, feature, smooth))
    }

    /// As [`MeshSdf::query`], but first walks across faces from `hint`: while the point's
    /// projection leaves the current face, step to the face across the edge it leaves by,
    /// never across a crease. A walk that ends inside a face with the point outside (or on a
    /// convex edge between smooth faces) gives that feature; with the point inside, it steps
    /// on to the convex edge neighbour whose plane is nearest from inside (across creases too) and
    /// gives that face if the point projects into it. A walk that meets a crease, loops, runs
    /// long, ends on a face farther than `max_dist` or inside where its nearest plane does not
    /// hold the point falls back to the hierarchy, so that no face within `max_dist` is missed
    /// (a fan's plane seen from just inside the surface it closes). On a locally convex smooth
    /// surface — a condyle, the contact's target — the walk finds the closest feature; it is
    /// for points near the surface (contact search).
    pub fn query_walk(&self, p: &Vec3, max_dist: f64, hint: u32, smooth: bool) -> Option<SdQuery> {
        let mut end = hint;
        self.walk(p, max_dist, hint, smooth, &mut end)
    }

    /// As [`MeshSdf::query_walk`], also giving the face the walk ended on (the answer's, or
    /// where it found the point too far or met a crease): a hint for the next query of a
    /// point that has no answer (a cluster of samples far from the surface, which otherwise
    /// walks from somewhere else each time).
    pub fn query_walk_ending(
        &self,
        p: &Vec3,
        max_dist: f64,
        hint: u32,
        smooth: bool,
    ) -> (Option<SdQuery>, u32) {
        let mut end = hint;
        let q = self.walk(p, max_dist, hint, smooth, &mut end);
        (q, end)
    }
}

#[cfg(test)]
mod tests;
