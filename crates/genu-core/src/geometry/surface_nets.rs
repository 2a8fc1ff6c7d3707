//! Surface nets: the boundary of an implicit solid `{p : f(p) < 0}` as a triangle mesh, from
//! `f` sampled on a rectilinear grid (Gibson 1998, "Constrained elastic surface nets"; the
//! naive variant without relaxation).
//!
//! One vertex per grid cell the surface crosses, at the mean of the points where `f`,
//! linearly interpolated along the cell's twelve edges, changes sign; one quad (two
//! triangles) per grid edge with a sign change, joining the vertices of the four cells around
//! it and wound so that its normal points to the side where `f ≥ 0` (outward). Where the
//! grid's outermost nodes are all outside (`f > 0`), the mesh is closed; it is watertight and
//! manifold wherever no cell holds two pieces of surface (features thinner than a cell).
//! Used for the bones genu draws, whose shapes are smooth unions of simple solids.

use crate::geometry::mesh::TriMesh;
use crate::math::Vec3;

/// The mesh of `{f < 0}` over the grid `xs × ys × zs` (each ascending, at least two nodes;
/// units as `f`'s). Deterministic: vertices numbered by cell, faces by edge.
pub fn surface_nets(f: impl Fn(Vec3) -> f64, xs: &[f64], ys: &[f64], zs: &[f64]) -> TriMesh {
    let (nx, ny, nz) = (xs.len(), ys.len(), zs.len());
    let node = |i: usize, j: usize, k: usize| (i * ny + j) * nz + k;
    let mut v = vec![0.0; nx * ny * nz];
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                v[node(i, j, k)] = f(Vec3::new(xs[i], ys[j], zs[k]));
            }
        }
    }
    resolve_ambiguous_faces(&mut v, [nx, ny, nz]);
    let inside = |x: f64| x < 0.0;
    let at = |i: usize, j: usize, k: usize| Vec3::new(xs[i], ys[j], zs[k]);
    // a vertex per crossed cell (cells indexed by their lowest node)
    let (cx, cy, cz) = (
        nx.saturating_sub(1),
        ny.saturating_sub(1),
        nz.saturating_sub(1),
    );
    let cell = |i: usize, j: usize, k: usize| (i * cy + j) * cz + k;
    let mut vertex_of = vec![u32::MAX; cx * cy * cz];
    let mut vertices = Vec::new();
    const EDGES: [([usize; 3], [usize; 3]); 12] = [
        ([0, 0, 0], [1, 0, 0]),
        ([0, 1, 0], [1, 1, 0]),
        ([0, 0, 1], [1, 0, 1]),
        ([0, 1, 1], [1, 1, 1]),
        ([0, 0, 0], [0, 1, 0]),
        ([1, 0, 0], [1, 1, 0]),
        ([0, 0, 1], [0, 1, 1]),
        ([1, 0, 1], [1, 1, 1]),
        ([0, 0, 0], [0, 0, 1]),
        ([1, 0, 0], [1, 0, 1]),
        ([0, 1, 0], [0, 1, 1]),
        ([1, 1, 0], [1, 1, 1]),
    ];
    for i in 0..cx {
        for j in 0..cy {
            for k in 0..cz {
                let mut sum = Vec3::zeros();
                let mut n = 0usize;
                for (a, b) in EDGES {
                    let (pa, pb) = (
                        (i + a[0], j + a[1], k + a[2]),
                        (i + b[0], j + b[1], k + b[2]),
                    );
                    let (fa, fb) = (v[node(pa.0, pa.1, pa.2)], v[node(pb.0, pb.1, pb.2)]);
                    if inside(fa) != inside(fb) {
                        let s = fa / (fa - fb);
                        let (qa, qb) = (at(pa.0, pa.1, pa.2), at(pb.0, pb.1, pb.2));
                        sum += qa + (qb - qa) * s;
                        n += 1;
                    }
                }
                if n > 0 {
                    vertex_of[cell(i, j, k)] = vertices.len() as u32;
                    vertices.push(sum / n as f64);
                }
            }
        }
    }
    // a quad per crossed edge with four cells around it
    let mut faces = Vec::new();
    let mut quad = |q: [u32; 4], outward_positive: bool, vertices: &[Vec3]| {
        let q = if outward_positive {
            q
        } else {
            [q[0], q[3], q[2], q[1]]
        };
        // split along the shorter diagonal
        let d02 = (vertices[q[0] as usize] - vertices[q[2] as usize]).norm_squared();
        let d13 = (vertices[q[1] as usize] - vertices[q[3] as usize]).norm_squared();
        if d02 <= d13 {
            faces.push([q[0], q[1], q[2]]);
            faces.push([q[0], q[2], q[3]]);
        } else {
            faces.push([q[0], q[1], q[3]]);
            faces.push([q[1], q[2], q[3]]);
        }
    };
    for i in 0..nx {
        for j in 0..ny {
            for k in 0..nz {
                let here = inside(v[node(i, j, k)]);
                // along x: cells (i, j−1..j, k−1..k), the (y, z) plane counter-clockwise about +x
                if i + 1 < nx && j > 0 && k > 0 && j < cy && k < cz {
                    let there = inside(v[node(i + 1, j, k)]);
                    if here != there {
                        let q = [
                            vertex_of[cell(i, j - 1, k - 1)],
                            vertex_of[cell(i, j, k - 1)],
                            vertex_of[cell(i, j, k)],
                            vertex_of[cell(i, j - 1, k)],
                        ];
                        quad(q, here, &vertices);
                    }
                }
                // along y: cells (i−1..i, j, k−1..k), the (z, x) plane about +y
                if j + 1 < ny && i > 0 && k > 0 && i < cx && k < cz {
                    let there = inside(v[node(i, j + 1, k)]);
                    if here != there {
                        let q = [
                            vertex_of[cell(i - 1, j, k - 1)],
                            vertex_of[cell(i - 1, j, k)],
                            vertex_of[cell(i, j, k)],
                            vertex_of[cell(i, j, k - 1)],
                        ];
                        quad(q, here, &vertices);
                    }
                }
                // along z: cells (i−1..i, j−1..j, k), the (x, y) plane about +z
                if k + 1 < nz && i > 0 && j > 0 && i < cx && j < cy {
                    let there = inside(v[node(i, j, k + 1)]);
                    if here != there {
                        let q = [
                            vertex_of[cell(i - 1, j - 1, k)],
                            vertex_of[cell(i, j - 1, k)],
                            vertex_of[cell(i, j, k)],
                            vertex_of[cell(i - 1, j, k)],
                        ];
                        quad(q, here, &vertices);
                    }
                }
            }
        }
    }
    TriMesh { vertices, faces }
}

/// Removes the grid faces whose four corners alternate in sign (two pieces of surface
/// crossing one face, which one vertex per cell would join into edges of four triangles): the
/// corner nearest the surface (smallest |f|) changes side, which joins or parts the two pieces
/// there by less than a cell; repeated until no face alternates (a change can make a
/// neighbouring face alternate), at most 16 passes. Deterministic: faces in node order.
fn resolve_ambiguous_faces(v: &mut [f64], n: [usize; 3]) {
    let node = |i: usize, j: usize, k: usize| (i * n[1] + j) * n[2] + k;
    for _ in 0..16 {
        let mut changed = false;
        for i in 0..n[0] {
            for j in 0..n[1] {
                for k in 0..n[2] {
                    // the three faces with this node as their lowest corner
                    let faces = [
                        (j + 1 < n[1] && k + 1 < n[2]).then(|| {
                            [
                                node(i, j, k),
                                node(i, j + 1, k),
                                node(i, j + 1, k + 1),
                                node(i, j, k + 1),
                            ]
                        }),
                        (i + 1 < n[0] && k + 1 < n[2]).then(|| {
                            [
                                node(i, j, k),
                                node(i + 1, j, k),
                                node(i + 1, j, k + 1),
                                node(i, j, k + 1),
                            ]
                        }),
                        (i + 1 < n[0] && j + 1 < n[1]).then(|| {
                            [
                                node(i, j, k),
                                node(i + 1, j, k),
                                node(i + 1, j + 1, k),
                                node(i, j + 1, k),
                            ]
                        }),
                    ];
                    for c in faces.into_iter().flatten() {
                        let s = c.map(|x| v[x] < 0.0);
                        if s[0] == s[2] && s[1] == s[3] && s[0] != s[1] {
                            let m = c
                                .into_iter()
                                .min_by(|&a, &b| v[a].abs().total_cmp(&v[b].abs()))
                                .unwrap_or(c[0]);
                            // to the other side, as near the surface as it was
                            v[m] = if v[m] < 0.0 {
                                v[m].abs().max(f64::MIN_POSITIVE)
                            } else {
                                -v[m].abs().max(f64::MIN_POSITIVE)
                            };
                            changed = true;
                        }
                    }
                }
            }
        }
        if !changed {
            return;
        }
    }
}

/// Nodes from `a` to `b` (inclusive, `a < b`) at most `step` apart, evenly spaced.
pub fn nodes(a: f64, b: f64, step: f64) -> Vec<f64> {
    let n = ((b - a) / step).ceil().max(1.0) as usize;
    (0..=n).map(|i| a + (b - a) * i as f64 / n as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// A sphere of radius 10 on a 1-unit grid, and on a grid coarser along y: closed, wound
    /// outward (positive volume within 3 % of 4/3 π r³: the vertices sit on the chords), every
    /// vertex within a cell's diagonal of the sphere and none outside it by more than 1 %.
    #[test]
    fn a_sphere_is_closed_outward_and_on_its_surface() {
        let r = 10.0;
        let f = |p: Vec3| p.norm() - r;
        for ys in [nodes(-12.0, 12.0, 1.0), {
            let mut y = nodes(-12.0, 0.0, 1.0);
            y.extend(nodes(0.0, 12.0, 2.5).into_iter().skip(1));
            y
        }] {
            let xs = nodes(-12.3, 12.0, 1.0);
            let zs = nodes(-11.9, 12.2, 1.0);
            let m = surface_nets(f, &xs, &ys, &zs);
            m.check_closed(Path::new("sphere")).unwrap();
            let vol = m.signed_volume();
            let exact = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            assert!(vol > 0.97 * exact && vol < 1.0 * exact, "{vol} vs {exact}");
            for p in &m.vertices {
                let d = p.norm() - r;
                assert!(d < 0.1 && d > -3f64.sqrt() * 2.5, "{p:?}: {d}");
            }
        }
    }

    /// Two spheres apart give two closed pieces; a solid reaching the grid's edge leaves
    /// that side open (the contract: outermost nodes outside for a closed mesh).
    #[test]
    fn separate_pieces_and_an_open_side() {
        let f = |p: Vec3| {
            (p - Vec3::new(-5.0, 0.0, 0.0))
                .norm()
                .min((p - Vec3::new(5.0, 0.0, 0.0)).norm())
                - 3.0
        };
        let g = nodes(-10.0, 10.0, 0.7);
        let m = surface_nets(f, &g, &g, &g);
        m.check_closed(Path::new("two")).unwrap();
        assert!(m.vertices.iter().any(|p| p.x < -2.0) && m.vertices.iter().any(|p| p.x > 2.0));
        assert!(m.vertices.iter().all(|p| p.x.abs() > 1.5));
        let half = |p: Vec3| p.norm() - 5.0;
        let h = nodes(-6.0, 6.0, 1.0);
        let m = surface_nets(half, &nodes(0.0, 6.0, 1.0), &h, &h);
        assert!(m.check_closed(Path::new("half")).is_err());
    }

    /// Two spheres a third of a cell apart along a grid face's diagonal, on grids offset
    /// across a cell: faces whose
    /// corners alternate in sign appear (two pieces crossing one face), and the mesh is still
    /// closed and manifold, its volume within 10 % of the two spheres'.
    #[test]
    fn nearly_touching_pieces_stay_manifold() {
        let r = 4.0;
        let f = |p: Vec3| {
            let c = Vec3::new(1.0, 1.0, 0.0) * ((r + 0.15) / 2f64.sqrt());
            (p + c).norm().min((p - c).norm()) - r
        };
        let mut ambiguous = 0;
        for k in 0..10 {
            let o = 0.1 * k as f64;
            let g = nodes(-10.0 + o, 10.0 + o, 1.0);
            let g2 = nodes(-10.0 + o * 0.7, 10.0 + o * 0.7, 1.0);
            let mut v: Vec<f64> = Vec::new();
            for &x in &g {
                for &y in &g2 {
                    for &z in &g {
                        v.push(f(Vec3::new(x, y, z)));
                    }
                }
            }
            let before = v.clone();
            resolve_ambiguous_faces(&mut v, [g.len(), g2.len(), g.len()]);
            ambiguous += usize::from(v != before);
            let m = surface_nets(f, &g, &g2, &g);
            m.check_closed(Path::new("touching")).unwrap();
            let exact = 2.0 * 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
            assert!(
                (m.signed_volume() / exact - 1.0).abs() < 0.1,
                "{}",
                m.signed_volume()
            );
        }
        assert!(ambiguous > 0, "no grid met an alternating face");
    }
}
