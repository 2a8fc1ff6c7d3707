//! Levels of detail for drawing: each mesh's triangles posed once, and a coarse copy by
//! vertex clustering for views where a millimetre is a pixel or two.

use genu_core::geometry::mesh::TriMesh;
use genu_core::math::Vec3;
use genu_core::mech::Pose;
use genu_core::memo::WeakMemo;

/// Vertex clustering cell of the coarse level of detail (mm): drawn while a millimetre is
/// at most [`COARSE_MAX_PX_PER_MM`] pixels, where its facets are a pixel or two.
pub const COARSE_CELL_MM: f64 = 2.0;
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

/// A part's triangles for drawing: position, normal, colour (mm), 9 floats per vertex, per
/// level of detail (the mesh, then its [`COARSE_CELL_MM`] clustering).
pub type PartTris = [Vec<f32>; 2];

/// A part's triangles placed at `world`, made once per mesh, pose and colour: every
/// re-simulation builds a scene, and its femoral side is the same for every variation (the
/// femoral component alone is 25 600 triangles).
pub(crate) fn part_tris(
    mesh: &std::sync::Arc<TriMesh>,
    world: &Pose,
    c: [f32; 3],
) -> std::sync::Arc<PartTris> {
    use std::sync::Arc;
    // the newest few: the fixed parts stay, the tibial ones change with each variation
    static MEMO: WeakMemo<TriMesh, ([u64; 12], [u32; 3]), Arc<PartTris>> = WeakMemo::new(16);
    let mut key = ([0; 12], c.map(f32::to_bits));
    for (k, v) in world.r.iter().chain(world.p.iter()).enumerate() {
        key.0[k] = v.to_bits();
    }
    MEMO.get(mesh, key, || Arc::new(posed_tris(mesh, world, c)))
}

/// A mesh's triangles placed at `world`, per level of detail (see [`PartTris`]).
fn posed_tris(mesh: &std::sync::Arc<TriMesh>, world: &Pose, c: [f32; 3]) -> PartTris {
    let coarse = coarse_mesh(mesh);
    let mut tris: PartTris = [Vec::new(), Vec::new()];
    for (lod, (verts, faces)) in [(&mesh.vertices, &mesh.faces), (&coarse.0, &coarse.1)]
        .into_iter()
        .enumerate()
    {
        tris[lod].reserve(faces.len() * 27);
        for f in faces {
            let [a, b, d] = f.map(|i| world.apply(&verts[i as usize]) * 1e3);
            let n = (b - a)
                .cross(&(d - a))
                .try_normalize(1e-12)
                .unwrap_or_else(Vec3::y);
            for v in [a, b, d] {
                tris[lod].extend_from_slice(&[
                    v.x as f32, v.y as f32, v.z as f32, n.x as f32, n.y as f32, n.z as f32, c[0],
                    c[1], c[2],
                ]);
            }
        }
    }
    tris
}

/// A mesh's vertices and triangles.
type Coarse = (Vec<Vec3>, Vec<[u32; 3]>);

/// A mesh's coarse level of detail (its own frame, m), clustered once per mesh: every
/// re-simulation builds a scene, and the built-in meshes are shared between them.
fn coarse_mesh(mesh: &std::sync::Arc<TriMesh>) -> std::sync::Arc<Coarse> {
    static MEMO: WeakMemo<TriMesh, (), std::sync::Arc<Coarse>> = WeakMemo::new(usize::MAX);
    MEMO.get(mesh, (), || {
        std::sync::Arc::new(cluster(&mesh.vertices, &mesh.faces, COARSE_CELL_MM * 1e-3))
    })
}
