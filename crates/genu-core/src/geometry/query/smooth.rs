//! The smooth signed distance's ingredients: crease-aware vertex, edge and corner normals,
//! and the evaluation of a query at its closest feature (the law in [`super`]).

use super::{Feature, MeshSdf, SdQuery};
use crate::geometry::mesh::{corners_by_vertex, TriMesh};
use crate::math::{Mat3, Vec3};

impl MeshSdf {
    /// Face normals, barycentric gradients, angle-weighted vertex normals and crease-aware
    /// corner normals (faces meeting at a cosine below `cos_crease` do not share them).
    #[allow(
        clippy::type_complexity,
        reason = "four per-face tables, named where MeshSdf::with_edges takes them apart"
    )]
    pub(super) fn normals(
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
        // a vertex whose faces' normals cancel (two faces back to back) takes its first
        // face's normal: any unit direction keeps the sign test defined there
        let mut first_face = vec![u32::MAX; nv];
        for (i, f) in mesh.faces.iter().enumerate().rev() {
            for &v in f {
                first_face[v as usize] = i as u32;
            }
        }
        for (v, n) in vertex_normals.iter_mut().enumerate() {
            *n = match (n.try_normalize(1e-300), first_face[v]) {
                (Some(u), _) => u,
                (None, f) if f != u32::MAX => face_normals[f as usize],
                (None, _) => Vec3::y(),
            };
        }
        // per vertex its (face, corner) list, compressed, in face order
        let (start, corners) = corners_by_vertex(&mesh.faces, nv);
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

    /// The mesh's interpolated normal at a query's closest point — the face's crease-aware
    /// corner normals weighted by the closest point's barycentric coordinates, normalised:
    /// n_s = m/|m|, m = Σ_k b_k n_k — and its derivative with the query point,
    /// `∂n_s/∂p = Σ_k a_k g_kᵀ` with a_k = (I − n_s n_sᵀ) n_k / |m| and g_k = ∂b_k/∂p: the
    /// barycentric gradient on a face, ±e/|e|² along an edge e, none at a vertex. Across a
    /// smooth edge or vertex it is continuous, and where the closest point jumps between two
    /// faces (a point on their medial plane) it moves by that jump over the radius, not by the
    /// faces' angle. Returns (n_s, ∂n_s/∂p).
    pub fn interpolated_normal(&self, q: &SdQuery) -> (Vec3, Mat3) {
        let fi = q.face as usize;
        // the face's packed record (its barycentric maps and corner normals in one place)
        let fw = &self.walk[fi];
        let (g, cn) = (&fw.g, &fw.cn);
        let b = fw.bary(&q.closest);
        let m = b[0] * cn[0] + b[1] * cn[1] + b[2] * cn[2];
        let len = m.norm();
        let n = m / len;
        let grads = match q.feature {
            Feature::Face => *g,
            Feature::Edge(k) => {
                let v = self.mesh.tri(fi);
                let (k0, k1) = (k as usize, (k as usize + 1) % 3);
                let e = v[k1] - v[k0];
                let de = e / e.norm_squared();
                let mut d = [Vec3::zeros(); 3];
                d[k0] = -de;
                d[k1] = de;
                d
            }
            Feature::Vertex(_) => [Vec3::zeros(); 3],
        };
        let mut dn = Mat3::zeros();
        for k in 0..3 {
            dn += ((cn[k] - n * n.dot(&cn[k])) / len) * grads[k].transpose();
        }
        (n, dn)
    }

    pub(super) fn evaluate(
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
            return self.face_query(p, face, closest, smooth);
        }
        // on the feature itself (to rounding, relative to the mesh's size): no direction
        if dist <= self.zero_distance {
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
        let exact = (sign * dist, sign * u, sign * hess);
        let (d_tan, g_tan, h_tan) = self.tangent_terms(p, fi, closest, feature, exact);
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

    /// A face-interior query: the flat distance, or the smooth one ½ (d_flat + d_tan) with its
    /// gradient and the face's constant Hessian (module doc of [`super`]).
    fn face_query(&self, p: &Vec3, face: u32, closest: Vec3, smooth: bool) -> SdQuery {
        let fi = face as usize;
        let diff = p - closest;
        let feature = Feature::Face;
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
        SdQuery {
            sd: 0.5 * (d_flat + d_tan),
            normal: 0.5 * grad,
            hessian: self.face_hessians[fi],
            closest,
            flat: d_flat,
            face,
            feature,
        }
    }

    /// The tangent-plane terms (h, its gradient, its Hessian) at an edge or vertex feature
    /// where a smooth vertex meets: h_k = (p − v_k)·n_k at the feature's corners, weighted as
    /// the closest point lies; a corner that is not smooth takes the `exact` distance (with
    /// its gradient and Hessian) there.
    fn tangent_terms(
        &self,
        p: &Vec3,
        fi: usize,
        closest: Vec3,
        feature: Feature,
        (exact, exact_grad, exact_hess): (f64, Vec3, Mat3),
    ) -> (f64, Vec3, Mat3) {
        let f = self.mesh.faces[fi];
        let vertex = |k: usize| f[k] as usize;
        let cn = &self.corner_normals[fi];
        match feature {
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
                            (exact, exact_grad, exact_hess)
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
        }
    }
}
