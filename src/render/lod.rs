//! Levels of detail for drawing: each mesh's triangles posed once, and a coarse copy by
//! vertex clustering for views where a millimetre is a pixel or two.

use genu_core::geometry::mesh::TriMesh;
use genu_core::math::Vec3;
use genu_core::memo::WeakMemo;

/// Vertex clustering cell of the coarse level of detail (mm): drawn while a millimetre is
/// at most [`COARSE_MAX_PX_PER_MM`] pixels, where its facets are a pixel or two.
pub const COARSE_CELL_MM: f64 = 2.0;
/// The coarse cell of the bones (mm): smooth, matte and large, their 3 mm facets shade as
/// smoothly as the implant's 2 mm ones in the default views, with half the triangles (the
/// generated femur and tibia: 11 898 and 13 399 triangles at 2 mm, 5 946 and 7 121 at 3 mm).
pub const BONE_COARSE_CELL_MM: f64 = 3.0;
/// The coarse level is drawn up to this many pixels per millimetre (the default views show
/// ≈ 1; zoomed in, the full meshes are drawn).
pub const COARSE_MAX_PX_PER_MM: f64 = 1.25;

/// A display simplification by vertex clustering: vertices in one `cell`-sized cube (in the
/// vertices' units) merge at their mean, triangles whose corners fell together are dropped, as
/// are repeats.
/// For drawing only (a software rasterizer pays per triangle: the femoral component's 25 600
/// triangles cover a few thousand pixels in the default view); the physics uses the meshes
/// as they are. Deterministic: clusters are numbered in vertex order.
pub fn cluster(verts: &[Vec3], faces: &[[u32; 3]], cell: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    use std::collections::{HashMap, HashSet};
    let mut index: HashMap<[i64; 3], u32> = HashMap::new();
    let mut sums: Vec<(Vec3, f64)> = Vec::new();
    let of: Vec<u32> = verts
        .iter()
        .map(|v| {
            let key = [
                (v.x / cell).floor() as i64,
                (v.y / cell).floor() as i64,
                (v.z / cell).floor() as i64,
            ];
            let k = *index.entry(key).or_insert_with(|| {
                sums.push((Vec3::zeros(), 0.0));
                (sums.len() - 1) as u32
            });
            sums[k as usize].0 += v;
            sums[k as usize].1 += 1.0;
            k
        })
        .collect();
    let merged: Vec<Vec3> = sums.iter().map(|(s, n)| s / *n).collect();
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    for f in faces {
        let g = f.map(|i| of[i as usize]);
        if g[0] == g[1] || g[1] == g[2] || g[0] == g[2] {
            continue;
        }
        let mut key = g;
        key.sort_unstable();
        if seen.insert(key) {
            out.push(g);
        }
    }
    (merged, out)
}

/// A part's triangles for drawing: position (mm), normal, colour and material (rgb, then 1
/// for metal, 0 for matte), 10 floats per vertex, per level of detail (the mesh, then its
/// [`COARSE_CELL_MM`] clustering).
pub type PartTris = [Vec<f32>; 2];

/// A part's triangles in its mesh's own frame (mm), made once per mesh, colour and coarse
/// cell: every re-simulation builds a scene, and a part only moves in it (the GPU places it;
/// a tibial component's variation moves the tibia and its parts).
pub(crate) fn part_tris(
    mesh: &std::sync::Arc<TriMesh>,
    c: [f32; 4],
    coarse_cell_mm: f64,
) -> std::sync::Arc<PartTris> {
    use std::sync::Arc;
    static MEMO: WeakMemo<TriMesh, [u32; 5], Arc<PartTris>> = WeakMemo::new(32);
    let mut key = [0; 5];
    key[..4].copy_from_slice(&c.map(f32::to_bits));
    key[4] = (coarse_cell_mm as f32).to_bits();
    MEMO.get(mesh, key, || {
        Arc::new(part_triangles(mesh, c, coarse_cell_mm))
    })
}

/// Floats per vertex in [`PartTris`].
pub const VERTEX_FLOATS: usize = 10;

/// Faces meeting at a vertex at more than this angle keep their own normals there (a crease:
/// a component's side wall, a tray's edge); below it their normals are averaged (smooth
/// shading of curved surfaces).
pub const CREASE_DEG: f64 = 40.0;

/// A mesh's triangles in its own frame (mm), per level of detail (see [`PartTris`]), each
/// corner's normal the area-weighted mean of the normals of the faces at its vertex within
/// [`CREASE_DEG`] of its own face's.
fn part_triangles(mesh: &std::sync::Arc<TriMesh>, c: [f32; 4], coarse_cell_mm: f64) -> PartTris {
    let coarse = coarse_mesh(mesh, coarse_cell_mm);
    let mut tris: PartTris = [Vec::new(), Vec::new()];
    let cos_crease = CREASE_DEG.to_radians().cos();
    for (lod, (verts, faces)) in [(&mesh.vertices, &mesh.faces), (&coarse.0, &coarse.1)]
        .into_iter()
        .enumerate()
    {
        let posed: Vec<Vec3> = verts.iter().map(|v| v * 1e3).collect();
        // area-weighted face normals (the cross product), unit ones, and faces per vertex
        let area_n: Vec<Vec3> = faces
            .iter()
            .map(|f| {
                let [a, b, d] = f.map(|i| posed[i as usize]);
                (b - a).cross(&(d - a))
            })
            .collect();
        let unit: Vec<Vec3> = area_n
            .iter()
            .map(|n| n.try_normalize(1e-12).unwrap_or_else(Vec3::y))
            .collect();
        let mut at_vertex: Vec<Vec<u32>> = vec![Vec::new(); posed.len()];
        for (k, f) in faces.iter().enumerate() {
            for &i in f {
                at_vertex[i as usize].push(k as u32);
            }
        }
        tris[lod].reserve(faces.len() * 3 * VERTEX_FLOATS);
        for (k, f) in faces.iter().enumerate() {
            for &i in f {
                let v = posed[i as usize];
                let n = at_vertex[i as usize]
                    .iter()
                    .filter(|&&g| unit[g as usize].dot(&unit[k]) >= cos_crease)
                    .fold(Vec3::zeros(), |s, &g| s + area_n[g as usize])
                    .try_normalize(1e-12)
                    .unwrap_or(unit[k]);
                tris[lod].extend_from_slice(&[
                    v.x as f32, v.y as f32, v.z as f32, n.x as f32, n.y as f32, n.z as f32, c[0],
                    c[1], c[2], c[3],
                ]);
            }
        }
    }
    tris
}

/// A mesh's vertices and triangles.
pub(crate) type Coarse = (Vec<Vec3>, Vec<[u32; 3]>);

/// A mesh's coarse level of detail (its own frame, m) at a cell (mm), clustered once per mesh
/// and cell: every re-simulation builds a scene, and the built-in meshes are shared between
/// them.
pub(crate) fn coarse_mesh(mesh: &std::sync::Arc<TriMesh>, cell_mm: f64) -> std::sync::Arc<Coarse> {
    static MEMO: WeakMemo<TriMesh, u64, std::sync::Arc<Coarse>> = WeakMemo::new(usize::MAX);
    MEMO.get(mesh, cell_mm.to_bits(), || {
        std::sync::Arc::new(cluster(&mesh.vertices, &mesh.faces, cell_mm * 1e-3))
    })
}

/// A part's triangles with each corner's colour that of its vertex: `faces` per level of
/// detail (the mesh's, then its coarse mesh's: the order [`part_tris`] made them in),
/// `colours` per vertex of that level (display-encoded); positions, normals and material
/// as they were.
pub(crate) fn recoloured(
    base: &PartTris,
    faces: [&[[u32; 3]]; 2],
    colours: [&[[f32; 3]]; 2],
) -> PartTris {
    let mut out = base.clone();
    for lod in 0..2 {
        for (corner, v) in out[lod]
            .chunks_exact_mut(VERTEX_FLOATS)
            .zip(faces[lod].iter().flatten())
        {
            corner[6..9].copy_from_slice(&colours[lod][*v as usize]);
        }
    }
    out
}
