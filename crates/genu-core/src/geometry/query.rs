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

use crate::geometry::mesh::{EdgeTable, TriMesh};
use crate::math::{Mat3, Vec3};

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

#[derive(Debug, Clone)]
struct Node {
    lo: Vec3,
    hi: Vec3,
    /// For leaves: first triangle index into `order`; for inner nodes: the right child.
    start: u32,
    /// Leaf: triangle count; inner: 0.
    count: u32,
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
    /// Per face, in one record for the walk: the barycentric coordinates as affine functions
    /// of the point and the planes of the flat and tangent-plane distances.
    walk: Vec<FaceWalk>,
    nodes: Vec<Node>,
    order: Vec<u32>,
    /// |smooth − flat distance| ≤ slack.0 + slack.1 |flat| over every face's region (m, 1), see
    /// [`MeshSdf::smooth_slack`].
    slack: (f64, f64),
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

const LEAF: usize = 4;

/// Longest walk before falling back to the hierarchy: a step costs about 1/50 of a hierarchy
/// search, and after a millimetre jump (an assembly's touch-down) walks of 30–100 faces are
/// common (24 sent ≈ 1000 queries per model build to the hierarchy).
const WALK_STEPS: usize = 128;

/// One face's data for walking and for the smooth distance, packed together (a walk step
/// reads one record): b_k(p) = g_k·p + o_k, d_flat = n·p − d_n, (p − v_k)·n_k = n_k·p − d_k.
#[derive(Debug, Clone, Copy)]
struct FaceWalk {
    g: [Vec3; 3],
    o: [f64; 3],
    n: Vec3,
    dn: f64,
    cn: [Vec3; 3],
    dc: [f64; 3],
}

impl FaceWalk {
    #[inline]
    fn bary(&self, p: &Vec3) -> [f64; 3] {
        [
            self.g[0].dot(p) + self.o[0],
            self.g[1].dot(p) + self.o[1],
            self.g[2].dot(p) + self.o[2],
        ]
    }
}

fn closest_on_triangle(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> (Vec3, Feature) {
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

/// Meshes of at least this many faces build their per-face tables and their hierarchy on two
/// threads.
const TWO_THREADS: usize = 8192;

/// The bounding-volume hierarchy over a mesh's triangles: median splits along the longest
/// axis of each node's box, leaves of at most `LEAF` triangles; (nodes, triangle order).
fn build_bvh(mesh: &TriMesh) -> (Vec<Node>, Vec<u32>) {
    hierarchy(mesh, mesh.faces.len() >= TWO_THREADS)
}

/// The hierarchy, its root's two subtrees built on two threads if `two_threads` (the same
/// result either way).
fn hierarchy(mesh: &TriMesh, two_threads: bool) -> (Vec<Node>, Vec<u32>) {
    let nf = mesh.faces.len();
    let boxes: Vec<(Vec3, Vec3)> = (0..nf)
        .map(|i| {
            let [a, b, c] = mesh.tri(i);
            (a.inf(&b).inf(&c), a.sup(&b).sup(&c))
        })
        .collect();
    let centroids: Vec<Vec3> = (0..nf)
        .map(|i| {
            let [a, b, c] = mesh.tri(i);
            (a + b + c) / 3.0
        })
        .collect();
    let mut order: Vec<u32> = (0..nf as u32).collect();
    let mut nodes = Vec::new();
    if !two_threads {
        build_node(&boxes, &mut nodes, &mut order, &centroids, 0);
        return (nodes, order);
    }
    // the root's two subtrees on two threads, the right one's nodes appended
    // after the left one's — the same array, in the same depth-first order, as one thread
    // makes
    let Some(mid) = split(&boxes, &mut nodes, &mut order, &centroids, 0) else {
        return (nodes, order);
    };
    let (left, right) = order.split_at_mut(mid);
    let mut right_nodes = Vec::new();
    std::thread::scope(|s| {
        let h = s.spawn(|| build_node(&boxes, &mut right_nodes, right, &centroids, mid));
        build_node(&boxes, &mut nodes, left, &centroids, 0);
        h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
    });
    let offset = nodes.len() as u32;
    nodes[0].start = offset;
    nodes[0].count = 0;
    nodes.extend(right_nodes.into_iter().map(|mut n| {
        if n.count == 0 {
            n.start += offset;
        }
        n
    }));
    (nodes, order)
}

/// Pushes the node over `order` (the faces from `base` on) and, unless it is a leaf, orders
/// them about the median of their centroids along the node's longest axis; returns the split
/// (within `order`), or `None` for a leaf.
fn split(
    boxes: &[(Vec3, Vec3)],
    nodes: &mut Vec<Node>,
    order: &mut [u32],
    cent: &[Vec3],
    base: usize,
) -> Option<usize> {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for &t in order.iter() {
        let (a, b) = &boxes[t as usize];
        lo = lo.inf(a);
        hi = hi.sup(b);
    }
    nodes.push(Node {
        lo,
        hi,
        start: base as u32,
        count: order.len() as u32,
    });
    if order.len() <= LEAF {
        return None;
    }
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        cent[a as usize][axis].total_cmp(&cent[b as usize][axis])
    });
    Some(mid)
}

/// Builds the subtree over `order` (the faces from `base` on) into `nodes`; returns its root's
/// index. An inner node's `start` is its right child's index, its `count` 0.
fn build_node(
    boxes: &[(Vec3, Vec3)],
    nodes: &mut Vec<Node>,
    order: &mut [u32],
    cent: &[Vec3],
    base: usize,
) -> usize {
    let id = nodes.len();
    let Some(mid) = split(boxes, nodes, order, cent, base) else {
        return id;
    };
    let (left, right) = order.split_at_mut(mid);
    build_node(boxes, nodes, left, cent, base);
    let r = build_node(boxes, nodes, right, cent, base + mid);
    nodes[id].start = r as u32;
    nodes[id].count = 0;
    id
}

/// `(0..n).map(f).collect()`, by two threads (half the indices each) when `n` is large; the
/// same values in the same order either way.
fn per_face<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    if n < TWO_THREADS {
        return (0..n).map(f).collect();
    }
    let mid = n / 2;
    let (mut a, b) = std::thread::scope(|s| {
        let h = s.spawn(|| (mid..n).map(&f).collect::<Vec<T>>());
        let a: Vec<T> = (0..mid).map(&f).collect();
        (a, h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
    });
    a.extend(b);
    a
}

#[inline]
fn box_dist2(p: &Vec3, lo: &Vec3, hi: &Vec3) -> f64 {
    let mut d = 0.0;
    for k in 0..3 {
        let e = (lo[k] - p[k]).max(0.0).max(p[k] - hi[k]);
        d += e * e;
    }
    d
}

impl MeshSdf {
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
                (face_normals[i] + other.unwrap_or(face_normals[i])).normalize()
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
        let slack = per_face(nf, |i| {
            let (v, n, cn) = (mesh.tri(i), face_normals[i], &corner_normals[i]);
            let e = [(0, 1), (1, 2), (2, 0)].map(|(j, k)| (v[j] - v[k]).dot(&(cn[k] - cn[j])));
            let tilt = cn.iter().map(|c| 1.0 - n.dot(c)).fold(0.0, f64::max);
            (0.5 * quadratic_max(e), 0.5 * tilt)
        })
        .into_iter()
        .fold((0.0, 0.0), |a: (f64, f64), b| (a.0.max(b.0), a.1.max(b.1)));
        MeshSdf {
            slack,
            smooth_vertex,
            walk,
            smooth_neighbour,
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

    /// Face normals, barycentric gradients, angle-weighted vertex normals and crease-aware
    /// corner normals (faces meeting at a cosine below `cos_crease` do not share them).
    #[allow(clippy::type_complexity)]
    fn normals(
        mesh: &TriMesh,
        cos_crease: f64,
    ) -> (Vec<Vec3>, Vec<[Vec3; 3]>, Vec<Vec3>, Vec<[Vec3; 3]>) {
        let nf = mesh.faces.len();
        let mut face_normals = Vec::with_capacity(nf);
        let mut bary_grads = Vec::with_capacity(nf);
        for i in 0..nf {
            let [a, b, c] = mesh.tri(i);
            let cr = (b - a).cross(&(c - a));
            let area2 = cr.norm();
            let n = cr / area2;
            face_normals.push(n);
            let v = [a, b, c];
            bary_grads.push([0, 1, 2].map(|k| n.cross(&(v[(k + 2) % 3] - v[(k + 1) % 3])) / area2));
        }
        // angle-weighted vertex pseudo-normals, and each face corner's angle
        let nv = mesh.vertices.len();
        let mut vertex_normals = vec![Vec3::zeros(); nv];
        let mut angles = Vec::with_capacity(nf);
        for (i, f) in mesh.faces.iter().enumerate() {
            let v = mesh.tri(i);
            let a = [0, 1, 2].map(|k| {
                let e1 = (v[(k + 1) % 3] - v[k]).normalize();
                let e2 = (v[(k + 2) % 3] - v[k]).normalize();
                e1.dot(&e2).clamp(-1.0, 1.0).acos()
            });
            for k in 0..3 {
                vertex_normals[f[k] as usize] += a[k] * face_normals[i];
            }
            angles.push(a);
        }
        for n in &mut vertex_normals {
            *n = n.normalize();
        }
        // per vertex its (face, corner) list, compressed: the corners of vertex v are
        // `corners[start[v]..start[v + 1]]`, in face order
        let mut start = vec![0u32; nv + 1];
        for f in &mesh.faces {
            for &v in f {
                start[v as usize + 1] += 1;
            }
        }
        for v in 0..nv {
            start[v + 1] += start[v];
        }
        let mut fill = start.clone();
        let mut corners = vec![(0u32, 0u8); 3 * nf];
        for (i, f) in mesh.faces.iter().enumerate() {
            for (k, &v) in f.iter().enumerate() {
                corners[fill[v as usize] as usize] = (i as u32, k as u8);
                fill[v as usize] += 1;
            }
        }
        // a vertex whose faces' normals all lie within half the crease angle of its own normal
        // has every pair of them within the crease angle: each of its corners sums all its
        // faces, in the same order as `vertex_normals` did — the same bits, without the loop
        let half = (0.5 * cos_crease.clamp(-1.0, 1.0).acos() - 1e-6)
            .max(0.0)
            .cos();
        let uncreased: Vec<bool> = (0..nv)
            .map(|v| {
                corners[start[v] as usize..start[v + 1] as usize]
                    .iter()
                    .all(|&(j, _)| face_normals[j as usize].dot(&vertex_normals[v]) >= half)
            })
            .collect();
        let corner_normals: Vec<[Vec3; 3]> = (0..nf)
            .map(|i| {
                let f = mesh.faces[i];
                [0, 1, 2].map(|k| {
                    let v = f[k] as usize;
                    if uncreased[v] {
                        return vertex_normals[v];
                    }
                    let mut n = Vec3::zeros();
                    for &(j, c) in &corners[start[v] as usize..start[v + 1] as usize] {
                        if face_normals[j as usize].dot(&face_normals[i]) >= cos_crease {
                            n += angles[j as usize][c as usize] * face_normals[j as usize];
                        }
                    }
                    n.normalize()
                })
            })
            .collect();
        (face_normals, bary_grads, vertex_normals, corner_normals)
    }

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
            let [a, b, c] = self.mesh.tri(h as usize);
            let (q, f) = closest_on_triangle(p, &a, &b, &c);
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
                    let [a, b, c] = self.mesh.tri(t as usize);
                    let (q, f) = closest_on_triangle(p, &a, &b, &c);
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
    /// never across a crease. A walk that ends inside a face (or on a convex edge between
    /// smooth faces) gives that feature; one that meets a crease, loops or runs long falls back
    /// to the hierarchy. On a locally convex smooth surface — a condyle, the contact's target —
    /// the walk finds the closest feature; it is for points near the surface (contact search).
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

    /// The walk of [`MeshSdf::query_walk`], leaving the face it ended on in `end`.
    #[inline(always)]
    fn walk(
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
                    return None;
                }
                return Some(self.face_interior(p, f as u32, &b, d_flat, smooth));
            }
            // leave across the edge opposite the most negative coordinate: edge (k+1 → k+2)
            let edge = (kmin + 1) % 3;
            let next = self.smooth_neighbour[f][edge];
            if next == u32::MAX {
                break;
            }
            if next as usize == prev {
                // between two faces whose projections both exclude the point: a convex edge
                let v = self.mesh.tri(f);
                let (closest, feature) = closest_on_triangle(p, &v[0], &v[1], &v[2]);
                *end = f as u32;
                if (p - closest).norm() > max_dist {
                    return None;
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

    /// The (smooth) signed distance of a point whose projection falls inside face `f`, with
    /// its barycentric coordinates `b` and flat distance `d_flat` (see the module doc).
    #[inline]
    fn face_interior(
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

    fn evaluate(
        &self,
        p: &Vec3,
        face: u32,
        closest: Vec3,
        feature: Feature,
        smooth: bool,
    ) -> SdQuery {
        let fi = face as usize;
        let diff = p - closest;
        let dist = diff.norm();
        // A point whose projection onto the face's plane falls exactly on the face's boundary
        // is on the face's normal line: treat it as the face (the edge or vertex region
        // proper has a direction off the normal).
        let feature = if feature != Feature::Face
            && diff.cross(&self.face_normals[fi]).norm() <= 1e-12 * dist.max(1e-300)
        {
            Feature::Face
        } else {
            feature
        };
        let pseudo = match feature {
            Feature::Face => self.face_normals[fi],
            Feature::Edge(k) => self.edge_normals[fi][k as usize],
            Feature::Vertex(k) => self.vertex_normals[self.mesh.faces[fi][k as usize] as usize],
        };
        let sign = if diff.dot(&pseudo) >= 0.0 { 1.0 } else { -1.0 };
        if let Feature::Face = feature {
            let n = self.face_normals[fi];
            let d_flat = n.dot(&diff);
            if !smooth {
                return SdQuery {
                    sd: d_flat,
                    normal: n,
                    hessian: Mat3::zeros(),
                    closest,
                    flat: d_flat,
                    face,
                    feature,
                };
            }
            let v = self.mesh.tri(fi);
            let g = &self.bary_grads[fi];
            let cn = &self.corner_normals[fi];
            let mut d_tan = 0.0;
            let mut grad = n;
            for k in 0..3 {
                let bk = g[k].dot(&(closest - v[(k + 1) % 3])); // barycentric of the projection
                let hk = (p - v[k]).dot(&cn[k]);
                d_tan += bk * hk;
                grad += bk * cn[k] + hk * g[k];
            }
            // the gradient itself (unit to within the mesh's discretisation), so that forces
            // along it derive exactly from the distance
            return SdQuery {
                sd: 0.5 * (d_flat + d_tan),
                normal: 0.5 * grad,
                hessian: self.face_hessians[fi],
                closest,
                flat: d_flat,
                face,
                feature,
            };
        }
        if dist < 1e-15 {
            return SdQuery {
                sd: 0.0,
                normal: pseudo,
                hessian: Mat3::zeros(),
                closest,
                flat: 0.0,
                face,
                feature,
            };
        }
        let u = diff / dist;
        let proj = Mat3::identity() - u * u.transpose();
        let hess = match feature {
            Feature::Edge(k) => {
                let f = self.mesh.faces[fi];
                let e = (self.mesh.vertices[f[(k as usize + 1) % 3] as usize]
                    - self.mesh.vertices[f[k as usize] as usize])
                    .normalize();
                (proj - e * e.transpose()) / dist
            }
            _ => proj / dist,
        };
        let f = self.mesh.faces[fi];
        // the mesh vertex at corner k of the face
        let vertex = |k: usize| f[k] as usize;
        let smooth_feature = smooth
            && match feature {
                Feature::Edge(k) => {
                    self.smooth_vertex[vertex(k as usize)]
                        || self.smooth_vertex[vertex((k as usize + 1) % 3)]
                }
                Feature::Vertex(k) => self.smooth_vertex[vertex(k as usize)],
                Feature::Face => false,
            };
        if !smooth_feature {
            return SdQuery {
                sd: sign * dist,
                normal: sign * u,
                hessian: sign * hess,
                closest,
                flat: sign * dist,
                face,
                feature,
            };
        }
        // the faces' formula continued (module doc): h_k = (p − v_k)·n_k at the feature's
        // corners, weighted as the closest point lies
        let cn = &self.corner_normals[fi];
        let (d_tan, g_tan, h_tan) = match feature {
            Feature::Edge(k) => {
                let (a, b) = (k as usize, (k as usize + 1) % 3);
                let (va, vb) = (self.mesh.vertices[vertex(a)], self.mesh.vertices[vertex(b)]);
                let e = vb - va;
                let gs = e / e.norm_squared();
                let s = (closest - va).dot(&gs);
                if self.smooth_vertex[vertex(a)] && self.smooth_vertex[vertex(b)] {
                    let (ha, hb) = ((p - va).dot(&cn[a]), (p - vb).dot(&cn[b]));
                    let dn = cn[b] - cn[a];
                    (
                        (1.0 - s) * ha + s * hb,
                        (1.0 - s) * cn[a] + s * cn[b] + (hb - ha) * gs,
                        gs * dn.transpose() + dn * gs.transpose(),
                    )
                } else {
                    // one corner is not smooth: there h is the exact distance itself (the
                    // correction fades along the edge towards it, as over the faces)
                    let end = |c: usize, v: &Vec3| -> (f64, Vec3, Mat3) {
                        if self.smooth_vertex[vertex(c)] {
                            ((p - v).dot(&cn[c]), cn[c], Mat3::zeros())
                        } else {
                            (sign * dist, sign * u, sign * hess)
                        }
                    };
                    let ((ha, ga, hha), (hb, gb, hhb)) = (end(a, &va), end(b, &vb));
                    let dg = gb - ga;
                    (
                        (1.0 - s) * ha + s * hb,
                        (1.0 - s) * ga + s * gb + (hb - ha) * gs,
                        (1.0 - s) * hha + s * hhb + gs * dg.transpose() + dg * gs.transpose(),
                    )
                }
            }
            Feature::Vertex(k) => {
                let k = k as usize;
                (
                    (p - self.mesh.vertices[vertex(k)]).dot(&cn[k]),
                    cn[k],
                    Mat3::zeros(),
                )
            }
            Feature::Face => unreachable!("faces return above"),
        };
        SdQuery {
            sd: 0.5 * (sign * dist + d_tan),
            normal: 0.5 * (sign * u + g_tan),
            hessian: 0.5 * (sign * hess + h_tan),
            closest,
            flat: sign * dist,
            face,
            feature,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::primitives::{box_mesh, ellipsoid_mesh};

    /// The two-thread per-face map gives the serial map's values in its order, below and above
    /// the size where it splits (and for an odd count).
    #[test]
    fn per_face_tables_match_the_serial_map() {
        for n in [0, 1, 8191, 8192, 20_001] {
            let f = |i: usize| (i as f64).sqrt().sin();
            let serial: Vec<u64> = (0..n).map(|i| f(i).to_bits()).collect();
            let split: Vec<u64> = per_face(n, f).into_iter().map(f64::to_bits).collect();
            assert_eq!(split, serial, "n = {n}");
        }
    }

    /// A large mesh's hierarchy, its root's subtrees built on two threads, is the one a single
    /// thread builds: the same nodes in the same order, the same triangle order.
    #[test]
    fn the_two_thread_hierarchy_is_the_one_thread_one() {
        let m = ellipsoid_mesh(Vec3::new(0.03, 0.02, 0.025), 70, 140);
        assert!(m.faces.len() >= TWO_THREADS);
        let (nodes, order) = build_bvh(&m);
        let (one, one_order) = hierarchy(&m, false);
        assert_eq!(order, one_order);
        let key = |n: &Node| {
            (
                n.lo.map(f64::to_bits),
                n.hi.map(f64::to_bits),
                n.start,
                n.count,
            )
        };
        assert_eq!(
            nodes.iter().map(key).collect::<Vec<_>>(),
            one.iter().map(key).collect::<Vec<_>>()
        );
    }

    #[test]
    fn box_signed_distance_faces_edges_vertices() {
        let sdf = MeshSdf::new(box_mesh(Vec3::new(2.0, 2.0, 2.0)), 30.0);
        let q = sdf
            .query(&Vec3::new(0.2, 0.1, 0.5), 10.0, None, false)
            .unwrap();
        assert!((q.sd + 0.5).abs() < 1e-14);
        assert!((q.normal - Vec3::z()).norm() < 1e-14);
        let q = sdf
            .query(&Vec3::new(2.0, 0.0, 2.0), 10.0, None, false)
            .unwrap();
        assert!((q.sd - 2f64.sqrt()).abs() < 1e-14);
        assert!(matches!(q.feature, Feature::Edge(_)));
        let q = sdf
            .query(&Vec3::new(2.0, 2.0, 2.0), 10.0, None, false)
            .unwrap();
        assert!((q.sd - 3f64.sqrt()).abs() < 1e-14);
        assert!(matches!(q.feature, Feature::Vertex(_)));
        assert!(sdf
            .query(&Vec3::new(5.0, 0.0, 0.0), 1.0, None, false)
            .is_none());
    }

    #[test]
    fn smooth_distance_is_second_order_accurate_on_a_sphere() {
        let r = 0.022;
        let coarse = MeshSdf::new(ellipsoid_mesh(Vec3::repeat(r), 90, 180), 60.0);
        let mut worst_flat = 0.0f64;
        let mut worst_smooth = 0.0f64;
        for i in 0..200 {
            let t = 0.3 + 0.011 * i as f64;
            let dir = Vec3::new(
                t.cos() * (0.7 * t).sin(),
                t.sin() * (0.7 * t).sin(),
                (0.7 * t).cos(),
            );
            let p = dir * (r - 50e-6);
            let flat = coarse.query(&p, 1e-3, None, false).unwrap();
            let smooth = coarse.query(&p, 1e-3, None, true).unwrap();
            worst_flat = worst_flat.max((flat.sd + 50e-6).abs());
            worst_smooth = worst_smooth.max((smooth.sd + 50e-6).abs());
            assert!((smooth.normal - dir).norm() < 2e-3);
        }
        // facets of ≈ 0.77 mm: sagitta ≈ 3.4 µm; the smooth distance must be 10× better
        assert!(worst_flat > 1e-6, "{worst_flat}");
        assert!(
            worst_smooth < worst_flat / 10.0,
            "{worst_smooth} vs {worst_flat}"
        );
    }

    /// Checks the smooth distance's gradient and Hessian at `p` (answer `q`) against central
    /// differences of its value and gradient, 10 nm each way along each axis where both
    /// neighbours have the same closest feature; returns how many axes were checked.
    fn derivatives_match(sdf: &MeshSdf, p: &Vec3, q: &SdQuery, max_dist: f64) -> usize {
        let e = 1e-8;
        let mut checked = 0;
        for d in 0..3 {
            let mut dp = Vec3::zeros();
            dp[d] = e;
            let (qp, qm) = (
                sdf.query(&(p + dp), max_dist, None, true).unwrap(),
                sdf.query(&(p - dp), max_dist, None, true).unwrap(),
            );
            if qp.feature != q.feature
                || qm.feature != q.feature
                || qp.face != q.face
                || qm.face != q.face
            {
                continue;
            }
            assert!(
                ((qp.sd - qm.sd) / (2.0 * e) - q.normal[d]).abs() < 1e-6,
                "gradient {d} at {:?}",
                q.feature
            );
            let col = (qp.normal - qm.normal) / (2.0 * e);
            assert!(
                (col - q.hessian.column(d)).norm() < 1e-3 * (1.0 + q.hessian.norm()),
                "Hessian column {d} at {:?}: {col:?} against {:?}",
                q.feature,
                q.hessian.column(d)
            );
            checked += 1;
        }
        checked
    }

    /// The half (y < 0) of a faceted sphere of radius `r`: an open cap.
    fn open_cap(r: f64) -> TriMesh {
        let ball = ellipsoid_mesh(Vec3::repeat(r), 30, 60);
        let faces = (0..ball.faces.len())
            .filter(|&i| ball.tri(i).iter().map(|v| v.y).sum::<f64>() < 0.0)
            .map(|i| ball.faces[i])
            .collect();
        TriMesh {
            vertices: ball.vertices,
            faces,
        }
    }

    /// Outside a faceted sphere the closest feature passes from faces to edges and vertices
    /// all the time; the smooth distance goes on continuously there (it stepped by the smooth
    /// correction, ≈ 1 µm here, while those features took the exact distance), and its
    /// gradient and Hessian are those of its values there too.
    #[test]
    fn smooth_distance_is_continuous_across_edges_and_vertices_with_its_derivatives() {
        let r = 0.022;
        let sdf = MeshSdf::new(ellipsoid_mesh(Vec3::repeat(r), 30, 60), 60.0);
        let mut seen = [0usize; 3];
        let (mut worst_step, mut checked): (f64, usize) = (0.0, 0);
        for (k, h) in [50e-6, 0.3e-3].into_iter().enumerate() {
            // a line over the sphere, 1 µm steps
            let (a, b) = (
                Vec3::new(0.3, 0.9, 0.2 + 0.1 * k as f64).normalize(),
                Vec3::new(-0.2, 0.8, 0.5).normalize(),
            );
            let mut prev: Option<f64> = None;
            for i in 0..=20_000 {
                let t = i as f64 / 20_000.0;
                let p = (a * (1.0 - t) + b * t).normalize() * (r + h);
                let q = sdf.query(&p, 2e-3, None, true).unwrap();
                seen[match q.feature {
                    Feature::Face => 0,
                    Feature::Edge(_) => 1,
                    Feature::Vertex(_) => 2,
                }] += 1;
                if let Some(s0) = prev {
                    worst_step = worst_step.max((q.sd - s0).abs());
                }
                prev = Some(q.sd);
                // derivatives at edge and vertex points: central differences of the value and
                // of the gradient
                if q.feature != Feature::Face && i % 23 == 0 {
                    checked += derivatives_match(&sdf, &p, &q, 2e-3);
                }
            }
        }
        assert!(
            seen.iter().all(|&n| n > 20),
            "faces, edges, vertices crossed: {seen:?}"
        );
        assert!(checked > 30, "{checked} derivative checks");
        // the points keep their distance from the sphere; between points 1 µm apart the smooth
        // distance changes by its faceting error's slope (0.02 µm here), where a step of the
        // smooth correction would be tens of micrometres at 0.3 mm out (0.9 mm facets on a
        // 22 mm radius)
        assert!(
            worst_step < 0.1e-6,
            "largest step {:.3} µm",
            worst_step * 1e6
        );
    }

    /// Beyond an open surface's rim the distance is the exact one (the smooth formula's
    /// tangent planes would say nothing there, and its slack would not bound it).
    #[test]
    fn beyond_an_open_rim_the_distance_is_exact() {
        let r = 0.022;
        let sdf = MeshSdf::new(open_cap(r), 60.0);
        for k in 0..40 {
            let a = 0.157 * k as f64;
            let p = Vec3::new((r + 1e-3) * a.cos(), 2e-3, (r + 1e-3) * a.sin());
            let q = sdf.query(&p, 0.1, None, true).unwrap();
            assert_ne!(q.feature, Feature::Face);
            assert_eq!(q.sd, q.flat, "at {a} rad");
        }
    }

    /// Over an open cap, across its rim: the faces at the rim fade their smooth correction out
    /// towards it (its vertices are not smooth), so the distance does not step where the
    /// closest feature passes to the rim, where it is exact — on these 2.3 mm facets it
    /// stepped by up to the correction (≈ 20 µm). Its gradient and Hessian are those of its
    /// values there too.
    #[test]
    fn smooth_distance_is_continuous_onto_an_open_rim_with_its_derivatives() {
        let r = 0.022;
        let sdf = MeshSdf::new(open_cap(r), 60.0);
        let (mut worst_step, mut checked, mut beyond): (f64, usize, usize) = (0.0, 0, 0);
        for (k, h) in [50e-6, 0.3e-3].into_iter().enumerate() {
            // from over the cap's faces to beyond its rim, 1 µm steps
            let a = 0.4 + 0.7 * k as f64;
            let (from, to) = (
                Vec3::new(a.cos(), -0.25, a.sin()).normalize(),
                Vec3::new((a + 0.05).cos(), 0.02, (a + 0.05).sin()).normalize(),
            );
            let n = ((from - to).norm() * r / 1e-6) as usize;
            let mut prev: [Option<f64>; 2] = [None; 2];
            for i in 0..=n {
                let t = i as f64 / n as f64;
                let p = (from * (1.0 - t) + to * t).normalize() * (r + h);
                let q = sdf.query(&p, 5e-3, None, true).unwrap();
                beyond += (q.sd == q.flat && q.feature != Feature::Face) as usize;
                // beyond the rim the distance rises steeply (the closest point stays on the
                // rim): a step shows in the second difference, the slope does not
                if let [Some(s0), Some(s1)] = prev {
                    worst_step = worst_step.max((q.sd - 2.0 * s1 + s0).abs());
                }
                prev = [prev[1], Some(q.sd)];
                if i % 97 == 0 {
                    checked += derivatives_match(&sdf, &p, &q, 5e-3);
                }
            }
        }
        assert!(beyond > 500, "{beyond} points beyond the rim");
        assert!(checked > 100, "{checked} derivative checks");
        // the line's own curvature gives second differences of 0.04 µm here (23 µm without
        // the fading)
        assert!(
            worst_step < 0.1e-6,
            "largest second difference {:.3} µm",
            worst_step * 1e6
        );
    }

    /// The smooth distance stays within [`MeshSdf::smooth_slack`] of the flat one at points
    /// over every face (its centroid, edge midpoints and corners' neighbourhoods) from 2 mm
    /// inside to 2 mm outside — on a faceted sphere, on the TKA femoral component and on an
    /// open cap — and the bound is tight: some point comes within 70 % of it.
    #[test]
    fn smooth_distance_stays_within_its_slack() {
        let femoral = crate::geometry::implant::ImplantParams::default().femoral_component();
        // and an open cap, whose rim's faces fade their correction out
        for (name, mesh) in [
            ("sphere", ellipsoid_mesh(Vec3::repeat(0.022), 90, 180)),
            ("femoral component", femoral),
            ("open cap", open_cap(0.022)),
        ] {
            let sdf = MeshSdf::new(mesh.clone(), 30.0);
            let mut worst: f64 = 0.0;
            for i in 0..mesh.faces.len() {
                let [a, b, c] = mesh.tri(i);
                let n = (b - a).cross(&(c - a)).normalize();
                for w in [
                    [1.0, 1.0, 1.0],
                    [1.0, 1.0, 0.0],
                    [0.0, 1.0, 1.0],
                    [1.0, 0.0, 1.0],
                    [4.0, 1.0, 1.0],
                    [1.0, 4.0, 1.0],
                    [1.0, 1.0, 4.0],
                ] {
                    let x = (w[0] * a + w[1] * b + w[2] * c) / (w[0] + w[1] + w[2]);
                    for h in [-2e-3, -50e-6, 0.0, 50e-6, 2e-3] {
                        let p = x + h * n;
                        if let Some(q) = sdf.query_walk(&p, 4e-3, i as u32, true) {
                            let slack = sdf.smooth_slack(q.flat);
                            worst = worst.max((q.sd - q.flat).abs() / slack);
                            assert!(
                                (q.sd - q.flat).abs() <= slack,
                                "{name}, face {i}, h {h}: {:.3e} > slack {slack:.3e}",
                                (q.sd - q.flat).abs()
                            );
                        }
                    }
                }
            }
            assert!(
                worst > 0.7,
                "{name}: the slack is far above the largest difference ({worst:.2} of it)"
            );
        }
    }

    #[test]
    fn closest_points_match_parry() {
        use parry3d_f64::query::PointQuery;
        let m = crate::geometry::implant::ImplantParams::default()
            .condyle(crate::geometry::implant::Side::Medial);
        let sdf = MeshSdf::new(m.clone(), 30.0);
        let verts: Vec<parry3d_f64::math::Vector> = m
            .vertices
            .iter()
            .map(|v| parry3d_f64::math::Vector::new(v.x, v.y, v.z))
            .collect();
        let pm = parry3d_f64::shape::TriMesh::new(verts, m.faces.clone()).unwrap();
        for i in 0..300 {
            let t = i as f64 * 0.37;
            let p = Vec3::new(
                0.02 * t.sin(),
                -0.025 + 0.01 * (0.7 * t).cos(),
                0.022 + 0.012 * (1.3 * t).sin(),
            );
            let (_, q, _) = sdf.closest(&p, f64::INFINITY, None).unwrap();
            let proj = pm.project_local_point(parry3d_f64::math::Vector::new(p.x, p.y, p.z), false);
            let dp = ((proj.point.x - p.x).powi(2)
                + (proj.point.y - p.y).powi(2)
                + (proj.point.z - p.z).powi(2))
            .sqrt();
            assert!(
                ((p - q).norm() - dp).abs() < 1e-12,
                "{} vs {dp}",
                (p - q).norm()
            );
        }
    }

    #[test]
    fn bvh_matches_brute_force() {
        let m = ellipsoid_mesh(Vec3::new(0.03, 0.02, 0.01), 20, 40);
        let sdf = MeshSdf::new(m.clone(), 30.0);
        for i in 0..100 {
            let p = Vec3::new(
                (i as f64 * 0.37).sin() * 0.05,
                (i as f64 * 0.91).cos() * 0.04,
                (i as f64 * 0.13).sin() * 0.02,
            );
            let (_, q, _) = sdf.closest(&p, f64::INFINITY, None).unwrap();
            let brute = (0..m.faces.len())
                .map(|t| {
                    let [a, b, c] = m.tri(t);
                    (p - closest_on_triangle(&p, &a, &b, &c).0).norm()
                })
                .fold(f64::INFINITY, f64::min);
            assert!(((p - q).norm() - brute).abs() < 1e-14);
        }
    }
}
