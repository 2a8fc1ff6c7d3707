//! A mesh from arbitrary bytes used as a contact's surfaces: as the target, its
//! signed-distance queries (exact, smooth, walking) at points around it; as the sampled
//! side, its height grid. Never a panic; every answer finite; the closest point's distance
//! equals a brute-force search over all triangles.
//!
//! Input: byte 0 picks the format (even: STL, odd: OBJ) and byte 1 the grid's spacing and
//! direction; the rest is the mesh file.
#![no_main]

use genu_core::geometry::height_grid::HeightGrid;
use genu_core::geometry::mesh::{MeshUnit, TriMesh};
use genu_core::geometry::query::MeshSdf;
use genu_core::math::Vec3;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

/// The distance from `p` to the triangle `abc`: to its plane where `p` projects inside it,
/// else to the nearest of its edges (a degenerate triangle is its edges).
fn triangle_distance(p: &Vec3, a: &Vec3, b: &Vec3, c: &Vec3) -> f64 {
    let segment = |u: &Vec3, v: &Vec3| {
        let d = v - u;
        let t = if d.norm_squared() > 0.0 {
            ((p - u).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (p - (u + d * t)).norm()
    };
    let edges = segment(a, b).min(segment(b, c)).min(segment(c, a));
    let n = (b - a).cross(&(c - a));
    if n.norm() == 0.0 {
        return edges;
    }
    let n = n.normalize();
    let q = p - n * (p - a).dot(&n);
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|(u, v)| (*v - *u).cross(&(q - *u)).dot(&n) >= 0.0);
    if inside {
        (p - q).norm().min(edges)
    } else {
        edges
    }
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let (ext, unit) = if data[0] % 2 == 0 {
        ("stl", MeshUnit::Mm)
    } else {
        ("obj", MeshUnit::M)
    };
    let Ok(mesh) = TriMesh::from_bytes(&data[2..], ext, unit, Path::new("fuzz")) else {
        return;
    };
    // a fuzzer's mesh stays small: the brute force below is quadratic
    if mesh.faces.len() > 2000 {
        return;
    }
    let (lo, hi) = mesh.bounding_box().expect("a mesh with faces has a box");
    let size = (hi - lo).norm();
    let mid = (lo + hi) / 2.0;
    let sdf = MeshSdf::new(mesh.clone(), 30.0);
    let mut points = vec![mid, lo, hi, lo - (hi - lo) * 0.25];
    for f in 0..mesh.faces.len().min(16) {
        let [a, b, c] = mesh.tri(f);
        points.push((a + b + c) / 3.0 + (b - a) * 0.3);
    }
    for p in &points {
        let brute = (0..mesh.faces.len())
            .map(|f| {
                let [a, b, c] = mesh.tri(f);
                triangle_distance(p, &a, &b, &c)
            })
            .fold(f64::INFINITY, f64::min);
        let (_, q, _) = sdf
            .closest(p, f64::INFINITY, None)
            .expect("some triangle is closest");
        let d = (p - q).norm();
        assert!(
            (d - brute).abs() <= 1e-9 * size.max(1e-9),
            "closest {d} vs brute force {brute} at {p:?}"
        );
        for smooth in [false, true] {
            let s = sdf
                .query(p, f64::INFINITY, None, smooth)
                .expect("a query without a limit answers");
            assert!(s.sd.is_finite() && s.flat.is_finite(), "{s:?}");
            assert!(s.normal.iter().all(|x| x.is_finite()), "{s:?}");
            assert!(s.hessian.iter().all(|x| x.is_finite()), "{s:?}");
            assert!((s.flat.abs() - brute).abs() <= 1e-9 * size.max(1e-9), "{s:?} vs {brute}");
            if let Some(w) = sdf.query_walk(p, f64::INFINITY, 0, smooth) {
                assert!(w.sd.is_finite() && w.normal.iter().all(|x| x.is_finite()), "{w:?}");
            }
        }
    }
    let dirs = [Vec3::x(), Vec3::y(), Vec3::z(), Vec3::new(1.0, 1.0, 1.0)];
    let dir = dirs[(data[1] % 4) as usize];
    let spacing = size / (4.0 + (data[1] / 4) as f64);
    if let Ok(g) = HeightGrid::from_mesh(&mesh, &dir, spacing) {
        assert_eq!(g.points.len(), g.nu * g.nv);
        assert!(g.points.iter().all(|p| p.iter().all(|c| c.is_finite())));
    }
});
