//! Triangle meshes: reading OBJ (tobj) and binary/ASCII STL (stl_io), unit scaling,
//! validation (finite, non-degenerate, closed, outward), writing reproducible OBJ, and mass
//! properties from a closed mesh and a density.

use crate::error::{Error, Result};
use crate::math::{Mat3, Vec3};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// A triangle mesh in metres, counter-clockwise (outward) winding.
#[derive(Debug, Clone, PartialEq)]
pub struct TriMesh {
    /// Vertex positions (m).
    pub vertices: Vec<Vec3>,
    /// Triangles as vertex indices, counter-clockwise seen from outside.
    pub faces: Vec<[u32; 3]>,
}

/// Length unit of a mesh file's coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MeshUnit {
    /// Millimetres (the default for implant CAD).
    Mm,
    /// Metres.
    M,
}

impl MeshUnit {
    /// Metres per file unit.
    pub fn to_m(self) -> f64 {
        match self {
            MeshUnit::Mm => 1e-3,
            MeshUnit::M => 1.0,
        }
    }
}

/// Mass properties of a homogeneous solid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    /// Mass (kg).
    pub mass_kg: f64,
    /// Centre of mass in the mesh frame (m).
    pub com_m: Vec3,
    /// Inertia tensor about the centre of mass, mesh axes (kg·m²).
    pub inertia_kg_m2: Mat3,
}

fn mesh_err(file: &Path, message: impl Into<String>) -> Error {
    Error::Mesh {
        file: file.to_path_buf(),
        message: message.into(),
    }
}

/// The largest coordinate magnitude an STL file may hold (its units): welding keys vertices
/// by their coordinates rounded to 10⁻¹² units, and beyond this the keys would leave the
/// integers' range.
pub const MAX_COORDINATE: f64 = 1e6;

impl TriMesh {
    /// Reads an OBJ or STL file (by extension), scaling coordinates to metres.
    pub fn load(path: &Path, unit: MeshUnit) -> Result<TriMesh> {
        let bytes = crate::budget::read_file(path, crate::budget::MAX_MESH_BYTES, "mesh file")?;
        Self::from_file_bytes(&bytes, path, unit)
    }

    /// Parses the bytes read from the file `path`, in its format by extension.
    pub fn from_file_bytes(bytes: &[u8], path: &Path, unit: MeshUnit) -> Result<TriMesh> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        Self::from_bytes(bytes, &ext, unit, path)
    }

    /// Parses mesh bytes of the given format (`obj` or `stl`); `name` is used in errors.
    pub fn from_bytes(bytes: &[u8], ext: &str, unit: MeshUnit, name: &Path) -> Result<TriMesh> {
        let mesh = Self::parse_file_units(bytes, ext, name)?;
        let s = unit.to_m();
        let mesh = TriMesh {
            vertices: mesh.vertices.iter().map(|v| v * s).collect(),
            faces: mesh.faces,
        };
        mesh.check_basic(name)?;
        Ok(mesh)
    }

    /// Parses mesh bytes of the given format in the file's own units, without the checks
    /// [`TriMesh::from_bytes`] makes after (degenerate triangles): for a report on the mesh
    /// ([`super::mesh_report`]).
    pub fn parse_file_units(bytes: &[u8], ext: &str, name: &Path) -> Result<TriMesh> {
        Ok(match ext {
            "obj" => Self::parse_obj(bytes, name)?,
            "stl" => Self::parse_stl(bytes, name)?,
            other => {
                return Err(mesh_err(
                    name,
                    format!("unknown mesh format '.{other}': expected .obj or .stl"),
                ))
            }
        })
    }

    fn parse_obj(bytes: &[u8], name: &Path) -> Result<TriMesh> {
        let (vertices, faces) = super::obj::read(bytes, name)?;
        Ok(TriMesh { vertices, faces })
    }

    fn parse_stl(bytes: &[u8], name: &Path) -> Result<TriMesh> {
        let triangles = super::stl::triangles(bytes, name)?;
        // before welding, which keys vertices by rounded coordinates: a NaN would round to 0
        // and a coordinate beyond the key's range would saturate, both merging vertices that
        // are not the same
        for (i, v) in triangles.iter().flatten().enumerate() {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(mesh_err(
                    name,
                    format!(
                        "triangle {} has a non-finite coordinate (corner {})",
                        i / 3 + 1,
                        i % 3 + 1
                    ),
                ));
            }
            if v.iter().any(|c| c.abs() > MAX_COORDINATE) {
                return Err(mesh_err(
                    name,
                    format!(
                        "triangle {} has a corner beyond ±{MAX_COORDINATE:e} (the file's units): coordinates that large are not supported",
                        i / 3 + 1
                    ),
                ));
            }
        }
        if triangles.is_empty() {
            return Err(mesh_err(name, "STL file has no triangles"));
        }
        let faces = (0..triangles.len() as u32)
            .map(|k| [3 * k, 3 * k + 1, 3 * k + 2])
            .collect();
        let vertices = triangles.into_iter().flatten().collect();
        Ok(TriMesh { vertices, faces }.welded(0.0))
    }

    /// Merges vertices closer than `tol_m` (exact duplicates for 0), in the order of their
    /// first appearance, and drops the faces that merging left with two corners the same
    /// (vertices no face uses stay).
    pub fn welded(&self, tol_m: f64) -> TriMesh {
        let q = if tol_m > 0.0 { 1.0 / tol_m } else { 1e12 };
        let mut map: HashMap<[i64; 3], u32> = HashMap::new();
        let mut remap = Vec::with_capacity(self.vertices.len());
        let mut vertices = Vec::new();
        for v in &self.vertices {
            let key = [
                (v.x * q).round() as i64,
                (v.y * q).round() as i64,
                (v.z * q).round() as i64,
            ];
            let id = *map.entry(key).or_insert_with(|| {
                vertices.push(*v);
                (vertices.len() - 1) as u32
            });
            remap.push(id);
        }
        let faces = self
            .faces
            .iter()
            .map(|f| {
                [
                    remap[f[0] as usize],
                    remap[f[1] as usize],
                    remap[f[2] as usize],
                ]
            })
            .filter(|f| f[0] != f[1] && f[1] != f[2] && f[0] != f[2])
            .collect();
        TriMesh { vertices, faces }
    }

    /// Finite coordinates, valid indices, at least one triangle and no degenerate (zero-area)
    /// one.
    fn check_basic(&self, name: &Path) -> Result<()> {
        if self.faces.is_empty() {
            return Err(mesh_err(
                name,
                "no triangle is left: every one is degenerate (its corners coincide)",
            ));
        }
        for (i, v) in self.vertices.iter().enumerate() {
            if !v.iter().all(|c| c.is_finite()) {
                return Err(mesh_err(
                    name,
                    format!("vertex {} has a non-finite coordinate", i + 1),
                ));
            }
        }
        let n = self.vertices.len() as u32;
        let scale = self
            .bounding_box()
            .map(|(lo, hi)| (hi - lo).norm())
            .unwrap_or(1.0)
            .max(1e-12);
        for (i, f) in self.faces.iter().enumerate() {
            if f.iter().any(|&k| k >= n) {
                return Err(mesh_err(
                    name,
                    format!("triangle {} refers to a vertex that does not exist", i + 1),
                ));
            }
            let a = self.tri(i);
            let area2 = (a[1] - a[0]).cross(&(a[2] - a[0])).norm();
            if area2 <= 1e-14 * scale * scale {
                return Err(mesh_err(
                    name,
                    format!(
                        "triangle {} is degenerate (zero area, vertices {} {} {})",
                        i + 1,
                        f[0] + 1,
                        f[1] + 1,
                        f[2] + 1
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Scans the directed edges: an edge used twice in the same direction is an error; returns
    /// the number of boundary edges (without a reverse twin) and the first one.
    fn edge_scan(&self, name: &Path) -> Result<(usize, Option<(u32, u32)>)> {
        Self::edge_scan_of(&EdgeTable::new(&self.faces), name)
    }

    fn edge_scan_of(edges: &EdgeTable, name: &Path) -> Result<(usize, Option<(u32, u32)>)> {
        if let Some((a, b)) = edges.duplicate {
            return Err(mesh_err(
                name,
                format!("edge between vertices {} and {} is used twice in the same direction: triangles are inconsistently oriented or the mesh is non-manifold", a + 1, b + 1),
            ));
        }
        Ok(edges.boundary)
    }

    /// Checks that the triangles are consistently oriented (no edge used twice in the same
    /// direction) and returns how many boundary edges the surface has (0: closed). An open,
    /// consistently oriented surface can be a contact target: its outward side is where its
    /// triangles' normals point.
    pub fn check_oriented(&self, name: &Path) -> Result<usize> {
        self.edge_scan(name).map(|(b, _)| b)
    }

    /// As [`TriMesh::check_oriented`], with the mesh's edge table built already.
    pub fn check_oriented_with(edges: &EdgeTable, name: &Path) -> Result<usize> {
        Self::edge_scan_of(edges, name).map(|(b, _)| b)
    }

    /// Checks that the mesh is closed and consistently, outwardly oriented — required where
    /// inside/outside or a volume is needed (mass from density).
    pub fn check_closed(&self, name: &Path) -> Result<()> {
        self.check_closed_with(&EdgeTable::new(&self.faces), name)
    }

    /// As [`TriMesh::check_closed`], with the mesh's edge table built already (it depends on the
    /// faces only: a transformed copy's table is the same).
    pub fn check_closed_with(&self, edges: &EdgeTable, name: &Path) -> Result<()> {
        let (boundary, first) = Self::edge_scan_of(edges, name)?;
        if let Some((a, b)) = first {
            let mut ab = [a, b];
            ab.sort();
            return Err(mesh_err(
                name,
                format!("mesh is open: {boundary} boundary edges (e.g. between vertices {} and {}); a closed surface is required", ab[0] + 1, ab[1] + 1),
            ));
        }
        if self.signed_volume() <= 0.0 {
            return Err(mesh_err(name, "mesh encloses a non-positive volume: its triangles face inwards (clockwise winding)"));
        }
        Ok(())
    }

    /// The three corners of triangle `i`.
    #[inline]
    pub fn tri(&self, i: usize) -> [Vec3; 3] {
        let f = self.faces[i];
        [
            self.vertices[f[0] as usize],
            self.vertices[f[1] as usize],
            self.vertices[f[2] as usize],
        ]
    }

    /// Axis-aligned bounding box (min, max), `None` for an empty mesh.
    pub fn bounding_box(&self) -> Option<(Vec3, Vec3)> {
        let first = *self.vertices.first()?;
        Some(
            self.vertices
                .iter()
                .fold((first, first), |(lo, hi), v| (lo.inf(v), hi.sup(v))),
        )
    }

    /// Volume enclosed (m³), positive for outward winding.
    pub fn signed_volume(&self) -> f64 {
        (0..self.faces.len())
            .map(|i| {
                let [a, b, c] = self.tri(i);
                a.dot(&b.cross(&c)) / 6.0
            })
            .sum()
    }

    /// Mass properties of the solid bounded by this closed mesh at `density_kg_m3`
    /// (divergence theorem over the tetrahedra from the origin to each face).
    pub fn mass_properties(&self, density_kg_m3: f64) -> MassProperties {
        let mut vol = 0.0;
        let mut first = Vec3::zeros();
        let mut second = Mat3::zeros();
        for i in 0..self.faces.len() {
            let [a, b, c] = self.tri(i);
            let v = a.dot(&b.cross(&c)) / 6.0;
            vol += v;
            let s = a + b + c;
            first += v * s / 4.0;
            // ∫ x xᵀ dV over the tetrahedron (0, a, b, c)
            second += v / 20.0
                * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
        }
        let com = first / vol;
        let c_com = second - vol * com * com.transpose();
        let inertia = (Mat3::identity() * c_com.trace() - c_com) * density_kg_m3;
        MassProperties {
            mass_kg: vol * density_kg_m3,
            com_m: com,
            inertia_kg_m2: inertia,
        }
    }

    /// Applies `x ↦ r x + t` to every vertex.
    pub fn transformed(&self, r: &Mat3, t: &Vec3) -> TriMesh {
        TriMesh {
            vertices: self.vertices.iter().map(|v| r * v + t).collect(),
            faces: self.faces.clone(),
        }
    }

    /// Appends another mesh.
    pub fn append(&mut self, other: &TriMesh) {
        let base = self.vertices.len() as u32;
        self.vertices.extend_from_slice(&other.vertices);
        self.faces.extend(
            other
                .faces
                .iter()
                .map(|f| [f[0] + base, f[1] + base, f[2] + base]),
        );
    }

    /// Writes the mesh as OBJ text in millimetres with 6 decimals (1 nm): byte-for-byte
    /// reproducible for the same mesh.
    pub fn to_obj_mm(&self, header: &str) -> String {
        let mut s = String::with_capacity(self.vertices.len() * 40 + self.faces.len() * 24);
        for line in header.lines() {
            let _ = writeln!(s, "# {line}");
        }
        for v in &self.vertices {
            let p = v * 1000.0;
            let _ = writeln!(s, "v {:.6} {:.6} {:.6}", clean(p.x), clean(p.y), clean(p.z));
        }
        for f in &self.faces {
            let _ = writeln!(s, "f {} {} {}", f[0] + 1, f[1] + 1, f[2] + 1);
        }
        s
    }
}

/// Avoids "-0.000000" in output.
fn clean(x: f64) -> f64 {
    if x.abs() < 5e-7 {
        0.0
    } else {
        x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Faces that share an edge or only a corner are neighbours; a disjoint one has none.
    #[test]
    fn corner_adjacency_links_faces_through_edges_and_corners() {
        let faces = [[0, 1, 2], [2, 1, 3], [3, 4, 5], [6, 7, 8]];
        let nb = corner_adjacency(&faces);
        assert_eq!(nb, vec![vec![1], vec![0, 2], vec![1], vec![]]);
    }

    /// A binary STL of `tris` (corners in the file's units).
    fn binary_stl(tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0u8; 12]);
            for v in t {
                for c in v {
                    b.extend_from_slice(&c.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0u8; 2]);
        }
        b
    }

    fn stl_error(tris: &[[[f32; 3]; 3]]) -> String {
        TriMesh::from_bytes(&binary_stl(tris), "stl", MeshUnit::Mm, Path::new("bad.stl"))
            .unwrap_err()
            .to_string()
    }

    /// Hostile STL files get a clear error, never a mesh without triangles (which panicked as
    /// a contact target) nor a NaN welded onto another vertex.
    #[test]
    fn an_stl_of_degenerate_nan_or_huge_triangles_is_refused() {
        let z = [0.0f32; 3];
        let x = [1.0f32, 0.0, 0.0];
        let y = [0.0f32, 1.0, 0.0];
        // every triangle's corners coincide: welding removes them all
        let e = stl_error(&[[z, z, x], [x, x, x]]);
        assert_eq!(
            e,
            "bad.stl: no triangle is left: every one is degenerate (its corners coincide)"
        );
        // a NaN corner beside the origin
        let e = stl_error(&[[z, x, y], [[f32::NAN, 0.0, 0.0], x, y]]);
        assert_eq!(
            e,
            "bad.stl: triangle 2 has a non-finite coordinate (corner 1)"
        );
        // coordinates whose welding keys would saturate (and merge distinct vertices)
        let e = stl_error(&[[z, x, [0.0, 3e18, 0.0]]]);
        assert!(
            e.starts_with("bad.stl: triangle 1 has a corner beyond ±1e6"),
            "{e}"
        );
        // a clean one loads
        let m = TriMesh::from_bytes(
            &binary_stl(&[[z, x, y]]),
            "stl",
            MeshUnit::Mm,
            Path::new("ok.stl"),
        )
        .unwrap();
        assert_eq!((m.vertices.len(), m.faces.len()), (3, 1));
    }
    use crate::geometry::primitives::box_mesh;

    /// The edge table pairs every edge with the face across it exactly as a search of all
    /// faces does, on a closed mesh and on one with a hole, and counts the boundary edges.
    /// The bucketed order of the half-edges is that of one sort of them all, on a closed mesh,
    /// one with a hole, one with a face twice (non-manifold) and one with a face flipped.
    #[test]
    fn half_edges_come_in_the_order_of_one_sort() {
        let closed = crate::geometry::primitives::ellipsoid_mesh(Vec3::new(1.0, 2.0, 3.0), 8, 16);
        let mut open = closed.clone();
        open.faces.remove(5);
        let mut twice = closed.clone();
        twice.faces.push(closed.faces[7]);
        let mut flipped = closed.clone();
        flipped.faces[3].swap(0, 1);
        for m in [&closed, &open, &twice, &flipped] {
            let mut want: Vec<(u64, u32)> = Vec::new();
            for (i, f) in m.faces.iter().enumerate() {
                for k in 0..3 {
                    let (a, b) = (f[k], f[(k + 1) % 3]);
                    want.push((
                        (a.min(b) as u64) << 32 | a.max(b) as u64,
                        (i as u32) << 2 | k as u32,
                    ));
                }
            }
            want.sort_unstable();
            assert_eq!(half_edges_sorted(&m.faces), want);
        }
        assert!(half_edges_sorted(&[]).is_empty());
    }

    #[test]
    fn edge_table_finds_the_face_across_each_edge() {
        let closed = crate::geometry::primitives::ellipsoid_mesh(Vec3::new(1.0, 2.0, 3.0), 8, 16);
        let mut open = closed.clone();
        open.faces.remove(5);
        for (m, holes) in [(&closed, 0), (&open, 3)] {
            let table = EdgeTable::new(&m.faces);
            let mut boundary = 0;
            for (i, f) in m.faces.iter().enumerate() {
                for k in 0..3 {
                    let (a, b) = (f[k], f[(k + 1) % 3]);
                    let want = m
                        .faces
                        .iter()
                        .position(|g| (0..3).any(|j| g[j] == b && g[(j + 1) % 3] == a))
                        .map(|j| j as u32);
                    assert_eq!(table.across(i, k), want, "face {i}, edge {k}");
                    boundary += usize::from(want.is_none());
                }
            }
            assert_eq!((boundary, table.boundary.0), (holes, holes));
        }
    }

    #[test]
    fn box_mass_properties_are_exact_and_move_with_the_mesh() {
        let (a, b, c) = (0.2, 0.1, 0.05);
        let m = box_mesh(Vec3::new(a, b, c));
        let p = m.mass_properties(1000.0);
        let mass = 1000.0 * a * b * c;
        assert!((p.mass_kg - mass).abs() < 1e-12);
        assert!(p.com_m.norm() < 1e-15);
        let ixx = mass * (b * b + c * c) / 12.0;
        assert!((p.inertia_kg_m2[(0, 0)] - ixx).abs() < 1e-12 * ixx.max(1.0));
        assert!(p.inertia_kg_m2[(0, 1)].abs() < 1e-15);
        let moved = m.transformed(
            &crate::math::exp_so3(&Vec3::new(0.0, 0.0, 0.3)),
            &Vec3::new(1.0, 2.0, 3.0),
        );
        let q = moved.mass_properties(1000.0);
        assert!((q.mass_kg - mass).abs() < 1e-12);
        assert!((q.com_m - Vec3::new(1.0, 2.0, 3.0)).norm() < 1e-12);
        assert!((q.inertia_kg_m2[(2, 2)] - mass * (a * a + b * b) / 12.0).abs() < 1e-12);
        m.check_closed(Path::new("box")).unwrap();
    }

    #[test]
    fn open_and_inverted_meshes_are_refused() {
        let mut m = box_mesh(Vec3::new(1.0, 1.0, 1.0));
        m.faces.pop();
        let e = m
            .check_closed(Path::new("open.obj"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("open.obj: mesh is open: 3 boundary edges"),
            "{e}"
        );
        let mut inv = box_mesh(Vec3::new(1.0, 1.0, 1.0));
        for f in &mut inv.faces {
            f.swap(1, 2);
        }
        let e = inv
            .check_closed(Path::new("inv.obj"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("face inwards"), "{e}");
    }

    #[test]
    fn obj_round_trip_in_mm() {
        let m = box_mesh(Vec3::new(0.01, 0.02, 0.03));
        let text = m.to_obj_mm("test box");
        let back =
            TriMesh::from_bytes(text.as_bytes(), "obj", MeshUnit::Mm, Path::new("x.obj")).unwrap();
        assert_eq!(back.faces.len(), m.faces.len());
        let key = |mesh: &TriMesh| {
            let mut t: Vec<[i64; 9]> = (0..mesh.faces.len())
                .map(|i| {
                    let v = mesh.tri(i);
                    let mut k = [0i64; 9];
                    for c in 0..3 {
                        for d in 0..3 {
                            k[c * 3 + d] = (v[c][d] * 1e9).round() as i64;
                        }
                    }
                    k
                })
                .collect();
            t.sort();
            t
        };
        assert_eq!(key(&back), key(&m));
        assert!((back.signed_volume() - m.signed_volume()).abs() < 1e-15);
    }

    #[test]
    fn degenerate_and_unknown_format_errors() {
        let text = "v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n";
        let e = TriMesh::from_bytes(text.as_bytes(), "obj", MeshUnit::Mm, Path::new("d.obj"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "d.obj: triangle 1 is degenerate (zero area, vertices 1 2 3)"
        );
        let e = TriMesh::from_bytes(b"", "ply", MeshUnit::Mm, Path::new("a.ply"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "a.ply: unknown mesh format '.ply': expected .obj or .stl"
        );
        let e = TriMesh::from_bytes(b"garbage", "stl", MeshUnit::Mm, Path::new("g.stl"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("g.stl: "), "{e}");
    }
}

/// Every half-edge as (undirected edge `a.min(b) << 32 | a.max(b)`, `face << 2 | k`), in
/// ascending order: bucketed by the smaller vertex (a counting sort), then each bucket (a
/// vertex's few edges) sorted — the order one sort of them all gives, at a fraction of its
/// cost (the femoral component's 77 000 half-edges: ≈ 46 → 8 M instructions).
fn half_edges_sorted(faces: &[[u32; 3]]) -> Vec<(u64, u32)> {
    let nv = vertex_count(faces);
    let mut start = vec![0usize; nv + 1];
    for f in faces {
        for k in 0..3 {
            start[f[k].min(f[(k + 1) % 3]) as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut keys = vec![(0u64, 0u32); faces.len() * 3];
    for (i, f) in faces.iter().enumerate() {
        for k in 0..3 {
            let (a, b) = (f[k], f[(k + 1) % 3]);
            let slot = &mut fill[a.min(b) as usize];
            keys[*slot] = (
                (a.min(b) as u64) << 32 | a.max(b) as u64,
                (i as u32) << 2 | k as u32,
            );
            *slot += 1;
        }
    }
    for v in 0..nv {
        keys[start[v]..start[v + 1]].sort_unstable();
    }
    keys
}

/// One more than the largest vertex index `faces` name (0 for none).
fn vertex_count(faces: &[[u32; 3]]) -> usize {
    faces
        .iter()
        .flatten()
        .copied()
        .max()
        .map_or(0, |m| m as usize + 1)
}

/// Per vertex of `nv` (at least [`vertex_count`] of `faces`), its corners — (face, corner
/// index) — in face order, compressed: vertex v's are `corners[start[v]..start[v + 1]]`.
/// Returns (start, corners).
pub fn corners_by_vertex(faces: &[[u32; 3]], nv: usize) -> (Vec<u32>, Vec<(u32, u8)>) {
    let mut start = vec![0u32; nv + 1];
    for f in faces {
        for &v in f {
            start[v as usize + 1] += 1;
        }
    }
    for v in 0..nv {
        start[v + 1] += start[v];
    }
    let mut fill = start.clone();
    let mut corners = vec![(0u32, 0u8); 3 * faces.len()];
    for (i, f) in faces.iter().enumerate() {
        for (k, &v) in f.iter().enumerate() {
            corners[fill[v as usize] as usize] = (i as u32, k as u8);
            fill[v as usize] += 1;
        }
    }
    (start, corners)
}

/// Per face of `faces`, the other faces that share a corner with it, in ascending order:
/// the adjacency a sampled contact's flood fill walks over (a corner is enough to connect two
/// faces of a contact patch).
pub fn corner_adjacency(faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    let (start, around) = corners_by_vertex(faces, vertex_count(faces));
    faces
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let mut nb: Vec<u32> = f
                .iter()
                .flat_map(|&v| &around[start[v as usize] as usize..start[v as usize + 1] as usize])
                .map(|&(j, _)| j)
                .filter(|&j| j as usize != i)
                .collect();
            nb.sort_unstable();
            nb.dedup();
            nb
        })
        .collect()
}

/// Per face, the faces that share an edge with it (two of its corners, whatever their
/// winding; every face of a non-manifold edge), sorted: the neighbours a flood fill over a
/// sampled surface's elements steps to.
pub fn edge_adjacency(faces: &[[u32; 3]]) -> Vec<Vec<u32>> {
    corner_adjacency(faces)
        .into_iter()
        .zip(faces)
        .map(|(nb, f)| {
            nb.into_iter()
                .filter(|&j| faces[j as usize].iter().filter(|v| f.contains(v)).count() >= 2)
                .collect()
        })
        .collect()
}

/// Which face lies across each edge of a triangle list, from the undirected edges in sorted
/// order (faster than hashing, and than looking each edge up, for the hundred-thousand-
/// triangle meshes genu loads).
#[derive(Debug, Clone)]
pub struct EdgeTable {
    /// Per face and edge k (corner k → corner k+1): the face holding the reverse edge, or
    /// `u32::MAX` (a boundary edge).
    across: Vec<[u32; 3]>,
    /// The smallest directed edge (a, b) that two faces share in the same direction, if any.
    duplicate: Option<(u32, u32)>,
    /// The number of edges without a reverse, and the smallest of them.
    boundary: (usize, Option<(u32, u32)>),
}

impl EdgeTable {
    /// Builds the table.
    pub fn new(faces: &[[u32; 3]]) -> EdgeTable {
        let keys = half_edges_sorted(faces);
        let directed = |e: u32| {
            let f = faces[(e >> 2) as usize];
            let k = (e & 3) as usize;
            (f[k], f[(k + 1) % 3])
        };
        let key = |(a, b): (u32, u32)| (a as u64) << 32 | b as u64;
        let mut across = vec![[u32::MAX; 3]; faces.len()];
        let mut duplicate: Option<(u32, u32)> = None;
        let mut boundary: (usize, Option<(u32, u32)>) = (0, None);
        let lowest = |slot: &mut Option<(u32, u32)>, e: (u32, u32)| {
            if slot.is_none_or(|s| key(e) < key(s)) {
                *slot = Some(e);
            }
        };
        let mut s = 0;
        while s < keys.len() {
            let mut e = s + 1;
            while e < keys.len() && keys[e].0 == keys[s].0 {
                e += 1;
            }
            // the group's entries by direction (a → b with a < b, or the reverse): counts and
            // the first of each
            let group = &keys[s..e];
            let (mut n, mut first) = ([0usize; 2], [u32::MAX; 2]);
            for &(_, x) in group {
                let (p, q) = directed(x);
                let d = usize::from(p > q);
                n[d] += 1;
                if first[d] == u32::MAX {
                    first[d] = x;
                }
            }
            for d in 0..2 {
                if n[d] > 1 {
                    lowest(&mut duplicate, directed(first[d]));
                }
            }
            if n[0] > 0 && n[1] > 0 {
                let (x, y) = (first[0], first[1]);
                across[(x >> 2) as usize][(x & 3) as usize] = y >> 2;
                across[(y >> 2) as usize][(y & 3) as usize] = x >> 2;
            } else {
                for &(_, x) in group {
                    boundary.0 += 1;
                    lowest(&mut boundary.1, directed(x));
                }
            }
            s = e;
        }
        EdgeTable {
            across,
            duplicate,
            boundary,
        }
    }

    /// The face across edge k (corner k → corner k+1) of face `face`.
    #[inline]
    pub fn across(&self, face: usize, k: usize) -> Option<u32> {
        Some(self.across[face][k]).filter(|&j| j != u32::MAX)
    }
}
