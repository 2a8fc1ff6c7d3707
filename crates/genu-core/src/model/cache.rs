//! Process-wide caches of immutable geometry, so that the many configurations of a sweep
//! (and the app's runs, a model built for each) share meshes, their closedness checks, mass
//! properties and distance structures instead of rebuilding them. Results are unaffected:
//! every cached value is a pure function of its key ([`crate::memo`]).

use super::builtin_mesh;
use super::spec::ModelSpec;
use crate::error::{Error, Result};
use crate::force::contact_hertz::HertzContact;
use crate::geometry::height_grid::HeightGrid;
use crate::geometry::mesh::{EdgeTable, MeshUnit, TriMesh};
use crate::geometry::primitives::ellipsoid_mesh;
use crate::geometry::query::MeshSdf;
use crate::geometry::search::SampleSearch;
use crate::math::Vec3;
use crate::mech::Pose;
use crate::memo::WeakMemo;
use crate::sync::lock;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

/// A model text's parsed form, memoised for the last few texts (a parse failure is not
/// kept: it is reported again). The spans in it point into the same text, so its errors
/// name the same lines.
pub fn spec(text: &str, parse: impl FnOnce() -> Result<ModelSpec>) -> Result<ModelSpec> {
    const KEEP: usize = 4;
    static M: Mutex<Vec<(Arc<str>, Arc<ModelSpec>)>> = Mutex::new(Vec::new());
    let known = lock(&M)
        .iter()
        .find(|(t, _)| **t == *text)
        .map(|(_, s)| s.clone());
    if let Some(s) = known {
        return Ok((*s).clone());
    }
    let spec = parse()?;
    let mut m = lock(&M);
    if m.len() >= KEEP {
        m.remove(0);
    }
    m.push((Arc::from(text), Arc::new(spec.clone())));
    Ok(spec)
}

fn meshes() -> &'static Mutex<HashMap<String, Arc<TriMesh>>> {
    static M: OnceLock<Mutex<HashMap<String, Arc<TriMesh>>>> = OnceLock::new();
    M.get_or_init(Default::default)
}

/// A mesh file's mesh, read and parsed once per process while the file stays the same, so
/// that a sweep's configurations and the app's runs (a model is built again for each) share
/// it and everything memoised for it here. The file is read again when its length or
/// modification time has changed, or when it was modified less than `RACY` before it was
/// last read (an edit in the same tick of the file system's clock keeps the time stamp),
/// and parsed again only if its bytes differ from those parsed.
pub fn file_mesh(path: &Path, unit: MeshUnit) -> Result<Arc<TriMesh>> {
    /// Per file: what it was, and its mesh.
    struct Entry {
        path: PathBuf,
        unit: MeshUnit,
        len: u64,
        modified: Option<std::time::SystemTime>,
        /// Whether the time stamp alone can tell a change (not modified within `RACY` of
        /// the read).
        settled: bool,
        bytes: Arc<[u8]>,
        mesh: Arc<TriMesh>,
    }
    const RACY: std::time::Duration = std::time::Duration::from_secs(2);
    const KEEP: usize = 32;
    static M: Mutex<Vec<Entry>> = Mutex::new(Vec::new());
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let meta = std::fs::metadata(path).map_err(io)?;
    let (len, modified) = (meta.len(), meta.modified().ok());
    let same = |e: &Entry| e.path == path && e.unit == unit;
    let unchanged = lock(&M)
        .iter()
        .find(|e| same(e) && e.settled && e.len == len && e.modified == modified)
        .map(|e| e.mesh.clone());
    if let Some(m) = unchanged {
        return Ok(m);
    }
    let read_at = std::time::SystemTime::now();
    let bytes: Arc<[u8]> =
        crate::budget::read_file(path, crate::budget::MAX_MESH_BYTES, "mesh file")?.into();
    let settled = modified.is_some_and(|t| read_at.duration_since(t).is_ok_and(|d| d >= RACY));
    let known = lock(&M)
        .iter()
        .find(|e| same(e) && e.bytes == bytes)
        .map(|e| e.mesh.clone());
    let mesh = match known {
        Some(m) => m,
        None => Arc::new(TriMesh::from_file_bytes(&bytes, path, unit)?),
    };
    let mut m = lock(&M);
    m.retain(|e| !same(e));
    if m.len() >= KEEP {
        m.remove(0);
    }
    m.push(Entry {
        path: path.to_path_buf(),
        unit,
        len,
        modified,
        settled,
        bytes,
        mesh: mesh.clone(),
    });
    Ok(mesh)
}

/// A built-in mesh, generated once per process.
pub fn builtin(name: &str) -> Option<Arc<TriMesh>> {
    if let Some(m) = lock(meshes()).get(name) {
        return Some(m.clone());
    }
    let m = Arc::new(builtin_mesh(name)?);
    lock(meshes()).insert(name.to_string(), m.clone());
    Some(m)
}

/// An ellipsoid's mesh (semi-axes in m), generated once per size for the last `KEEP` sizes
/// used, so that its closedness and mass properties are computed once too (a sweep's
/// configurations share them); older ones are dropped, so that a process that builds models
/// of ever new sizes (an editor's session, a fuzzer) does not grow without bound.
pub fn ellipsoid(r: &Vec3) -> Arc<TriMesh> {
    const KEEP: usize = 64;
    static M: Mutex<Vec<([u64; 3], Arc<TriMesh>)>> = Mutex::new(Vec::new());
    let key = [r.x.to_bits(), r.y.to_bits(), r.z.to_bits()];
    if let Some(m) = lock(&M)
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, m)| m.clone())
    {
        return m;
    }
    let m = Arc::new(ellipsoid_mesh(*r, 24, 48));
    let mut v = lock(&M);
    if v.len() >= KEEP {
        v.remove(0);
    }
    v.push((key, m.clone()));
    m
}

/// A mesh's edge table, built once per mesh: the closedness check and the distance
/// structures of the mesh placed anywhere share it (it depends on the faces only).
fn edges(mesh: &Arc<TriMesh>) -> Arc<EdgeTable> {
    static M: WeakMemo<TriMesh, (), Arc<EdgeTable>> = WeakMemo::new(usize::MAX);
    M.get(mesh, (), || Arc::new(EdgeTable::new(&mesh.faces)))
}

/// The closedness check of a mesh, done once per mesh.
pub fn check_closed(mesh: &Arc<TriMesh>, name: &Path) -> Result<()> {
    static M: WeakMemo<TriMesh, (), std::result::Result<(), String>> = WeakMemo::new(usize::MAX);
    let r = M.get(mesh, (), || {
        mesh.check_closed_with(&edges(mesh), Path::new(""))
            .map_err(|e| match e {
                Error::Mesh { message, .. } => message,
                other => other.to_string(),
            })
    });
    r.map_err(|message| Error::Mesh {
        file: name.to_path_buf(),
        message,
    })
}

/// The orientation check of a mesh ([`TriMesh::check_oriented`]) on its shared edge table:
/// its boundary edges, or the first edge wound against its neighbour.
pub fn check_oriented(mesh: &Arc<TriMesh>, name: &Path) -> Result<usize> {
    TriMesh::check_oriented_with(&edges(mesh), name)
}

/// A mesh's mass properties at unit density, computed once per mesh.
pub fn unit_mass(mesh: &Arc<TriMesh>) -> crate::geometry::mesh::MassProperties {
    static M: WeakMemo<TriMesh, (), crate::geometry::mesh::MassProperties> =
        WeakMemo::new(usize::MAX);
    M.get(mesh, (), || mesh.mass_properties(1.0))
}

/// The triangles of a mesh whose centroid c lies on the positive side of a plane,
/// (c − point)·normal > 0, with only the vertices they use (in their first use's order):
/// one compartment of a one-piece insert. Built once per (mesh, plane), so that what is
/// built on it (a height grid) is built once too.
pub fn side_of(mesh: &Arc<TriMesh>, point: &Vec3, normal: &Vec3) -> Arc<TriMesh> {
    static M: WeakMemo<TriMesh, [u64; 6], Arc<TriMesh>> = WeakMemo::new(usize::MAX);
    let key = [point.x, point.y, point.z, normal.x, normal.y, normal.z].map(f64::to_bits);
    M.get(mesh, key, || {
        let mut map = vec![u32::MAX; mesh.vertices.len()];
        let mut part = TriMesh {
            vertices: Vec::new(),
            faces: Vec::new(),
        };
        for (t, f) in mesh.faces.iter().enumerate() {
            let c = mesh.tri(t).iter().sum::<Vec3>() / 3.0;
            if (c - point).dot(normal) > 0.0 {
                part.faces.push(f.map(|v| {
                    if map[v as usize] == u32::MAX {
                        map[v as usize] = part.vertices.len() as u32;
                        part.vertices.push(mesh.vertices[v as usize]);
                    }
                    map[v as usize]
                }));
            }
        }
        Arc::new(part)
    })
}

/// A sampled surface's height grid and the candidate search over its nodes, in its mesh's
/// frame, or why the mesh cannot be sampled.
pub type Surface = std::result::Result<Arc<(HeightGrid, SampleSearch)>, String>;

/// A mesh's height grid along `dir` at `spacing` and its nodes' candidate search (mesh frame),
/// built once per key.
pub fn hertz_surface(mesh: &Arc<TriMesh>, dir: &Vec3, spacing: f64) -> Surface {
    static M: WeakMemo<TriMesh, [u64; 4], Surface> = WeakMemo::new(usize::MAX);
    let key = [dir.x, dir.y, dir.z, spacing].map(f64::to_bits);
    M.get(mesh, key, || {
        HeightGrid::from_mesh(mesh, dir, spacing).map(|g| {
            let search = HertzContact::search_for(&g);
            Arc::new((g, search))
        })
    })
}

/// The distance structure of a mesh placed by `pose`, built once per (mesh, pose).
pub fn sdf(mesh: &Arc<TriMesh>, pose: &Pose) -> Arc<MeshSdf> {
    static M: WeakMemo<TriMesh, [u64; 12], Arc<MeshSdf>> = WeakMemo::new(usize::MAX);
    let mut bits = [0u64; 12];
    for (k, v) in pose.r.iter().chain(pose.p.iter()).enumerate() {
        bits[k] = v.to_bits();
    }
    M.get(mesh, bits, || {
        Arc::new(MeshSdf::with_edges(
            mesh.transformed(&pose.r, &pose.p),
            30.0,
            Some(&edges(mesh)),
        ))
    })
}

/// `mesh` scaled by `scale` along its own axes, made once per mesh and scale while the mesh
/// lives (so that what is computed from the scaled mesh is shared too).
pub fn scaled(mesh: &Arc<TriMesh>, scale: [f64; 3]) -> Arc<TriMesh> {
    static M: WeakMemo<TriMesh, [u64; 3], Arc<TriMesh>> = WeakMemo::new(64);
    M.get(mesh, scale.map(f64::to_bits), || {
        let mut m = (**mesh).clone();
        for v in &mut m.vertices {
            *v = Vec3::new(v.x * scale[0], v.y * scale[1], v.z * scale[2]);
        }
        Arc::new(m)
    })
}

/// `mesh` mirrored through its z = 0 plane (z → −z), each face re-wound so it still faces
/// outward; shared process-wide like [`scaled`].
pub fn mirrored(mesh: &Arc<TriMesh>) -> Arc<TriMesh> {
    static M: WeakMemo<TriMesh, u8, Arc<TriMesh>> = WeakMemo::new(64);
    M.get(mesh, 0, || {
        let mut m = (**mesh).clone();
        for v in &mut m.vertices {
            v.z = -v.z;
        }
        for f in &mut m.faces {
            f.swap(1, 2);
        }
        Arc::new(m)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same size gives the same mesh; a size not used among the last 64 is dropped (a
    /// fuzzer's ever new ellipsoids grew the process to 2.6 GB before).
    #[test]
    fn ellipsoids_are_shared_and_bounded() {
        let r = |k: usize| Vec3::new(0.01 + k as f64 * 1e-6, 0.02, 0.03);
        let first = ellipsoid(&r(0));
        assert!(Arc::ptr_eq(&first, &ellipsoid(&r(0))));
        for k in 1..=64 {
            ellipsoid(&r(k));
        }
        assert_eq!(
            Arc::strong_count(&first),
            1,
            "the cache still holds the first"
        );
    }
    use crate::geometry::mesh::MeshUnit;

    #[test]
    fn geometry_caches_never_answer_for_a_dropped_mesh() {
        // many meshes created and dropped in turn: allocations get reused, the caches must not
        // hand one mesh's answers to another
        for k in 0..50 {
            let closed = Arc::new(crate::geometry::primitives::box_mesh(Vec3::repeat(
                0.01 + k as f64 * 1e-4,
            )));
            assert!(check_closed(&closed, Path::new("box")).is_ok());
            let m = unit_mass(&closed);
            let side = 0.01 + k as f64 * 1e-4;
            assert!(
                (m.mass_kg - side.powi(3)).abs() < 1e-15,
                "{k}: {} vs {}",
                m.mass_kg,
                side.powi(3)
            );
            drop(closed);
            let mut open = crate::geometry::primitives::box_mesh(Vec3::repeat(0.01));
            open.faces.pop();
            let open = Arc::new(open);
            assert!(
                check_closed(&open, Path::new("open")).is_err(),
                "{k}: an open mesh passed as closed"
            );
        }
    }

    #[test]
    fn a_mesh_file_is_parsed_once_while_it_stays_the_same() {
        let dir = std::env::temp_dir().join(format!("genu-mesh-cache-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("box.obj");
        let obj = |side_mm: u32| {
            crate::geometry::primitives::box_mesh(Vec3::repeat(side_mm as f64 * 1e-3))
                .to_obj_mm("box")
        };
        let side = |m: &TriMesh| {
            m.vertices
                .iter()
                .map(|v| v.x)
                .fold(f64::NEG_INFINITY, f64::max)
                * 2.0
        };
        std::fs::write(&path, obj(10)).unwrap();
        let a = file_mesh(&path, MeshUnit::Mm).unwrap();
        let b = file_mesh(&path, MeshUnit::Mm).unwrap();
        assert!(Arc::ptr_eq(&a, &b), "the same file was parsed twice");
        assert!((side(&a) - 0.010).abs() < 1e-9, "{}", side(&a));
        // rewritten at once (the same clock tick: the time stamp cannot tell) with other bytes
        // of the same length: read and parsed again
        let other = obj(12);
        assert_eq!(
            other.len(),
            obj(10).len(),
            "test setup: the two files should have one length"
        );
        std::fs::write(&path, &other).unwrap();
        let c = file_mesh(&path, MeshUnit::Mm).unwrap();
        assert!(
            (side(&c) - 0.012).abs() < 1e-9,
            "a changed file gave the old mesh: side {} m",
            side(&c)
        );
        // the same bytes written again: the mesh parsed before
        std::fs::write(&path, &other).unwrap();
        assert!(Arc::ptr_eq(&c, &file_mesh(&path, MeshUnit::Mm).unwrap()));
        // another unit is another mesh
        let m = file_mesh(&path, MeshUnit::M).unwrap();
        assert!((side(&m) - 12.0).abs() < 1e-6, "{}", side(&m));
        // a file gone is an error, not the mesh it held
        std::fs::remove_file(&path).unwrap();
        assert!(file_mesh(&path, MeshUnit::Mm).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
