//! Closed primitive meshes (box, UV sphere, ellipsoid, capped cylinder) for bodies, tests and
//! simple bone shapes. All are outward-wound and closed.

use crate::geometry::mesh::TriMesh;
use crate::math::Vec3;
use std::f64::consts::PI;

/// Axis-aligned box centred at the origin with the given full extents (m).
pub fn box_mesh(size: Vec3) -> TriMesh {
    let h = size / 2.0;
    let mut vertices = Vec::with_capacity(8);
    for i in 0..8 {
        let s = |bit: usize| if i & bit != 0 { 1.0 } else { -1.0 };
        vertices.push(Vec3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z));
    }
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut faces = Vec::new();
    for q in quads {
        faces.push([q[0], q[1], q[2]]);
        faces.push([q[0], q[2], q[3]]);
    }
    TriMesh { vertices, faces }
}

/// Ellipsoid with semi-axes `radii` (m), `n_lat` rings by `n_lon` meridians.
pub fn ellipsoid_mesh(radii: Vec3, n_lat: usize, n_lon: usize) -> TriMesh {
    let mut vertices = vec![Vec3::new(0.0, 0.0, -radii.z)];
    for i in 1..n_lat {
        let t = -PI / 2.0 + PI * i as f64 / n_lat as f64;
        for j in 0..n_lon {
            let p = 2.0 * PI * j as f64 / n_lon as f64;
            vertices.push(Vec3::new(
                radii.x * t.cos() * p.cos(),
                radii.y * t.cos() * p.sin(),
                radii.z * t.sin(),
            ));
        }
    }
    vertices.push(Vec3::new(0.0, 0.0, radii.z));
    let top = (vertices.len() - 1) as u32;
    let ring = |i: usize, j: usize| (1 + (i - 1) * n_lon + j % n_lon) as u32;
    let mut faces = Vec::new();
    for j in 0..n_lon {
        faces.push([0, ring(1, j + 1), ring(1, j)]);
        faces.push([top, ring(n_lat - 1, j), ring(n_lat - 1, j + 1)]);
    }
    for i in 1..n_lat - 1 {
        for j in 0..n_lon {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j + 1),
                ring(i + 1, j),
            );
            faces.push([a, b, c]);
            faces.push([a, c, d]);
        }
    }
    TriMesh { vertices, faces }
}

/// Capped cylinder along z from `z0` to `z1` (m) of radius `r`.
pub fn cylinder_mesh(r: f64, z0: f64, z1: f64, n: usize) -> TriMesh {
    let mut vertices = vec![Vec3::new(0.0, 0.0, z0), Vec3::new(0.0, 0.0, z1)];
    for z in [z0, z1] {
        for j in 0..n {
            let p = 2.0 * PI * j as f64 / n as f64;
            vertices.push(Vec3::new(r * p.cos(), r * p.sin(), z));
        }
    }
    let lo = |j: usize| (2 + j % n) as u32;
    let hi = |j: usize| (2 + n + j % n) as u32;
    let mut faces = Vec::new();
    for j in 0..n {
        faces.push([0, lo(j + 1), lo(j)]);
        faces.push([1, hi(j), hi(j + 1)]);
        faces.push([lo(j), lo(j + 1), hi(j + 1)]);
        faces.push([lo(j), hi(j + 1), hi(j)]);
    }
    TriMesh { vertices, faces }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn primitives_are_closed_with_the_right_volume() {
        for (m, v) in [
            (box_mesh(Vec3::new(1.0, 2.0, 3.0)), 6.0),
            (
                ellipsoid_mesh(Vec3::new(1.0, 2.0, 3.0), 64, 128),
                4.0 / 3.0 * PI * 6.0,
            ),
            (cylinder_mesh(1.0, -1.0, 2.0, 256), PI * 3.0),
        ] {
            m.check_closed(Path::new("p")).unwrap();
            assert!(
                (m.signed_volume() - v).abs() / v < 2e-3,
                "{} vs {v}",
                m.signed_volume()
            );
        }
    }
}
