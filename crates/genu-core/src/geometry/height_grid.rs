//! A surface sampled as a height field over a regular grid, and its C¹ interpolation.
//!
//! An insert's articular surface is a height field over the tray: seen along the tibial axis
//! every point of it is visible. [`HeightGrid`] samples such a surface at the nodes of a
//! regular grid in the plane perpendicular to a direction `dir` (node (i, j) at
//! `origin + i·h·u + j·h·v`, lifted along `dir` onto the surface). Functions of the surface
//! point — a penetration depth, the point itself — are approximated between the nodes by the
//! tensor-product cubic B-spline of the node values prefiltered with (−1, 8, −1)/6
//! ([`Stencil`], 6 × 6 nodes): C² everywhere (a Newton solve on the result sees a continuous
//! Jacobian, also across cells) and exact for cubics, so the maximum of a smooth depth field
//! is found to O(h⁴) without sampling finely.
//!
//! Beyond the last node row the stencil uses quadratic ghost values (g₋₁ = 3g₀ − 3g₁ + g₂,
//! so quadratics stay exact up to the border); nodes the
//! surface's outline does not cover (a rounded insert on its bounding rectangle) take the mean
//! height of their covered neighbours, layer by layer, and are flagged `outside`.

use crate::geometry::mesh::TriMesh;
use crate::math::Vec3;

/// A height-field sampling of a surface (coordinates in the body's frame, m).
#[derive(Debug, Clone)]
pub struct HeightGrid {
    /// Nodes along u.
    pub nu: usize,
    /// Nodes along v.
    pub nv: usize,
    /// Node spacing h (m).
    pub spacing: f64,
    /// Node surface points, index `i * nv + j` (m).
    pub points: Vec<Vec3>,
    /// Nodes beyond the surface's outline (heights extended from their neighbours).
    pub outside: Vec<bool>,
}

/// Nodes per axis in the interpolation window.
pub const WIDTH: usize = 6;

/// Interpolation weights at a grid position: per axis the first node of the 6-node window
/// and the weights and their first and second derivatives (per node spacing) on it.
#[derive(Debug, Clone, Copy)]
pub struct Stencil {
    /// First node index of the window, per axis.
    pub first: [usize; 2],
    /// Weights, per axis.
    pub w: [[f64; WIDTH]; 2],
    /// First derivatives of the weights (per node unit), per axis.
    pub dw: [[f64; WIDTH]; 2],
    /// Second derivatives of the weights (per node unit²), per axis.
    pub ddw: [[f64; WIDTH]; 2],
}

impl Stencil {
    /// Weight of window node (a, b): value, gradient, Hessian (node units).
    #[inline]
    pub fn weight(&self, a: usize, b: usize) -> (f64, [f64; 2], [f64; 3]) {
        let (wu, wv) = (self.w[0][a], self.w[1][b]);
        let (du, dv) = (self.dw[0][a], self.dw[1][b]);
        (
            wu * wv,
            [du * wv, wu * dv],
            [self.ddw[0][a] * wv, du * dv, wu * self.ddw[1][b]],
        )
    }
}

/// Uniform cubic B-spline weights of nodes −1, 0, 1, 2 at t ∈ [0, 1], with derivatives.
fn bspline(t: f64) -> ([f64; 4], [f64; 4], [f64; 4]) {
    let (t2, t3, u) = (t * t, t * t * t, 1.0 - t);
    (
        [
            u * u * u / 6.0,
            (3.0 * t3 - 6.0 * t2 + 4.0) / 6.0,
            (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) / 6.0,
            t3 / 6.0,
        ],
        [
            -u * u / 2.0,
            (3.0 * t2 - 4.0 * t) / 2.0,
            (-3.0 * t2 + 2.0 * t + 1.0) / 2.0,
            t2 / 2.0,
        ],
        [u, 3.0 * t - 2.0, 1.0 - 3.0 * t, t],
    )
}

/// One axis: position s ∈ [0, n−1] (node units) → window start and weights on 6 real nodes.
/// The B-spline's coefficients are the node values prefiltered by (−1, 8, −1)/6, which makes
/// the approximation exact for cubics; nodes beyond the border are quadratic extrapolations.
fn axis(s: f64, n: usize) -> (usize, [f64; WIDTH], [f64; WIDTH], [f64; WIDTH]) {
    let i = (s.max(0.0).floor() as usize).min(n - 2);
    let t = s - i as f64;
    let (b, db, ddb) = bspline(t);
    let first = (i as isize - 2).clamp(0, (n - WIDTH) as isize) as usize;
    if i >= 2 && i + 3 < n {
        // interior: the prefilter convolved with the B-spline weights, nodes i−2 … i+3
        let conv = |b: [f64; 4]| {
            [
                -b[0] / 6.0,
                (8.0 * b[0] - b[1]) / 6.0,
                (-b[0] + 8.0 * b[1] - b[2]) / 6.0,
                (-b[1] + 8.0 * b[2] - b[3]) / 6.0,
                (-b[2] + 8.0 * b[3]) / 6.0,
                -b[3] / 6.0,
            ]
        };
        return (first, conv(b), conv(db), conv(ddb));
    }
    let (mut ow, mut odw, mut oddw) = ([0.0; WIDTH], [0.0; WIDTH], [0.0; WIDTH]);
    let ni = n as isize;
    for k in 0..4 {
        let coef = i as isize - 1 + k as isize;
        for (off, p) in [(-1isize, -1.0 / 6.0), (0, 8.0 / 6.0), (1, -1.0 / 6.0)] {
            let node = coef + off;
            // quadratic ghosts: g₋₁ = 3g₀ − 3g₁ + g₂, g₋₂ = 6g₀ − 8g₁ + 3g₂ (and mirrored)
            let terms: [(isize, f64); 3] = match node {
                -1 => [(0, 3.0), (1, -3.0), (2, 1.0)],
                -2 => [(0, 6.0), (1, -8.0), (2, 3.0)],
                m if m == ni => [(ni - 1, 3.0), (ni - 2, -3.0), (ni - 3, 1.0)],
                m if m == ni + 1 => [(ni - 1, 6.0), (ni - 2, -8.0), (ni - 3, 3.0)],
                m => [(m, 1.0), (m, 0.0), (m, 0.0)],
            };
            for (m, c) in terms {
                let slot = (m - first as isize) as usize;
                ow[slot] += c * p * b[k];
                odw[slot] += c * p * db[k];
                oddw[slot] += c * p * ddb[k];
            }
        }
    }
    (first, ow, odw, oddw)
}

/// Two unit vectors completing `dir` to a right-handed frame (u, v, dir), chosen from the
/// coordinate axis least aligned with `dir`.
pub fn plane_axes(dir: &Vec3) -> (Vec3, Vec3) {
    let a = dir.abs();
    let e = if a.x <= a.y && a.x <= a.z {
        Vec3::x()
    } else if a.y <= a.z {
        Vec3::y()
    } else {
        Vec3::z()
    };
    let u = (e - dir * e.dot(dir)).normalize();
    (u, dir.cross(&u))
}

impl HeightGrid {
    /// Smallest number of nodes per axis (the cubic stencil's width).
    pub const MIN_NODES: usize = WIDTH;

    /// Samples a height function on `nu × nv` nodes `spacing` (m) apart: node (i, j) at
    /// `origin + i h u + j h v + height(i h, j h) dir` (`axes` = (origin, u, v, dir)).
    pub fn from_fn(
        (origin, u, v, dir): (Vec3, Vec3, Vec3, Vec3),
        (nu, nv): (usize, usize),
        spacing: f64,
        height: impl Fn(f64, f64) -> f64,
    ) -> HeightGrid {
        assert!(
            nu >= Self::MIN_NODES && nv >= Self::MIN_NODES,
            "a height grid needs at least 6 × 6 nodes"
        );
        let mut points = Vec::with_capacity(nu * nv);
        for i in 0..nu {
            for j in 0..nv {
                let (a, b) = (i as f64 * spacing, j as f64 * spacing);
                points.push(origin + a * u + b * v + height(a, b) * dir);
            }
        }
        HeightGrid {
            nu,
            nv,
            spacing,
            points,
            outside: vec![false; nu * nv],
        }
    }

    /// Samples the part of `mesh` facing `dir` (faces whose normal is within 84° of it) on a
    /// grid of `spacing` (m) aligned with the lowest covered corner; the topmost surface wins
    /// where several overlap. Errors (as text) when no face faces `dir` or the surface spans
    /// fewer than 6 nodes across.
    pub fn from_mesh(mesh: &TriMesh, dir: &Vec3, spacing: f64) -> Result<HeightGrid, String> {
        let dir = dir.normalize();
        let (u, v) = plane_axes(&dir);
        let facing: Vec<usize> = (0..mesh.faces.len())
            .filter(|&f| {
                let [a, b, c] = mesh.tri(f);
                let n = (b - a).cross(&(c - a));
                n.norm() > 0.0 && n.normalize().dot(&dir) > 0.1
            })
            .collect();
        if facing.is_empty() {
            return Err("no face of the sampled mesh faces the sample direction".into());
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for &f in &facing {
            for p in mesh.tri(f) {
                let q = [p.dot(&u), p.dot(&v)];
                for k in 0..2 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
        }
        let count = |k: usize| ((hi[k] - lo[k]) / spacing + 1e-6).floor() + 1.0;
        let nodes = count(0) * count(1);
        // a zero or non-finite spacing makes a NaN or an infinity
        if nodes.is_nan() || nodes > crate::budget::MAX_GRID_NODES {
            return Err(format!(
                "the sampled surface ({:.1} × {:.1} mm) at {:.3e} mm spans {nodes:.3e} grid nodes; at most {:.0e}: take a larger grid_mm",
                (hi[0] - lo[0]) * 1e3,
                (hi[1] - lo[1]) * 1e3,
                spacing * 1e3,
                crate::budget::MAX_GRID_NODES
            ));
        }
        let (nu, nv) = (count(0) as usize, count(1) as usize);
        if nu < Self::MIN_NODES || nv < Self::MIN_NODES {
            return Err(format!(
                "the sampled surface spans {nu} × {nv} grid nodes at {:.3} mm; at least {} per side are needed (use a smaller grid_mm)",
                spacing * 1e3,
                Self::MIN_NODES
            ));
        }
        let mut height: Vec<Option<f64>> = vec![None; nu * nv];
        for &f in &facing {
            let tri = mesh.tri(f);
            let q: Vec<[f64; 2]> = tri
                .iter()
                .map(|p| [p.dot(&u) - lo[0], p.dot(&v) - lo[1]])
                .collect();
            let hgt: Vec<f64> = tri.iter().map(|p| p.dot(&dir)).collect();
            let det = (q[1][0] - q[0][0]) * (q[2][1] - q[0][1])
                - (q[2][0] - q[0][0]) * (q[1][1] - q[0][1]);
            if det.abs() < 1e-30 {
                continue;
            }
            let range = |k: usize| {
                let mn = q.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min) / spacing;
                let mx = q.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max) / spacing;
                (
                    (mn - 1e-6).ceil().max(0.0) as usize,
                    ((mx + 1e-6).floor().max(0.0) as usize).min(if k == 0 {
                        nu - 1
                    } else {
                        nv - 1
                    }),
                )
            };
            let ((i0, i1), (j0, j1)) = (range(0), range(1));
            for i in i0..=i1 {
                for j in j0..=j1 {
                    let (x, y) = (i as f64 * spacing, j as f64 * spacing);
                    let b1 = ((x - q[0][0]) * (q[2][1] - q[0][1])
                        - (q[2][0] - q[0][0]) * (y - q[0][1]))
                        / det;
                    let b2 = ((q[1][0] - q[0][0]) * (y - q[0][1])
                        - (x - q[0][0]) * (q[1][1] - q[0][1]))
                        / det;
                    let b0 = 1.0 - b1 - b2;
                    if b0 < -1e-9 || b1 < -1e-9 || b2 < -1e-9 {
                        continue;
                    }
                    let h = b0 * hgt[0] + b1 * hgt[1] + b2 * hgt[2];
                    let slot = &mut height[i * nv + j];
                    *slot = Some(slot.map_or(h, |old: f64| old.max(h)));
                }
            }
        }
        let outside: Vec<bool> = height.iter().map(|h| h.is_none()).collect();
        if !extend_outline(&mut height, nu, nv) {
            return Err("no grid node lies on the sampled surface (use a smaller grid_mm)".into());
        }
        let height: Vec<f64> = height.into_iter().flatten().collect();
        let origin = lo[0] * u + lo[1] * v;
        let points = (0..nu * nv)
            .map(|k| {
                let (i, j) = (k / nv, k % nv);
                origin + (i as f64 * spacing) * u + (j as f64 * spacing) * v + height[k] * dir
            })
            .collect();
        Ok(HeightGrid {
            nu,
            nv,
            spacing,
            points,
            outside,
        })
    }

    /// The grid with every point mapped by `f` (e.g. into a body's centre-of-mass frame).
    pub fn mapped(mut self, f: impl Fn(&Vec3) -> Vec3) -> HeightGrid {
        for p in &mut self.points {
            *p = f(p);
        }
        self
    }

    /// Node index of (i, j).
    pub fn index(&self, i: usize, j: usize) -> usize {
        i * self.nv + j
    }

    /// Interpolation stencil at grid position `s` (node units, clamped to the grid).
    pub fn stencil(&self, s: [f64; 2]) -> Stencil {
        let (fu, wu, du, ddu) = axis(s[0].clamp(0.0, (self.nu - 1) as f64), self.nu);
        let (fv, wv, dv, ddv) = axis(s[1].clamp(0.0, (self.nv - 1) as f64), self.nv);
        Stencil {
            first: [fu, fv],
            w: [wu, wv],
            dw: [du, dv],
            ddw: [ddu, ddv],
        }
    }
}

/// Extends the covered nodes of an `nu × nv` grid over the uncovered ones, layer by layer:
/// each uncovered node next to a covered one takes the mean of its covered 4-neighbours
/// (−u, +u, −v, +v, summed in that order), all of a layer from the layer before (order
/// independent), in time proportional to the grid. False when no node is covered.
fn extend_outline(height: &mut [Option<f64>], nu: usize, nv: usize) -> bool {
    let neighbours = |k: usize| {
        let (i, j) = (k / nv, k % nv);
        [
            (i > 0).then(|| k - nv),
            (i + 1 < nu).then(|| k + nv),
            (j > 0).then(|| k - 1),
            (j + 1 < nv).then(|| k + 1),
        ]
        .into_iter()
        .flatten()
    };
    let mut queued = vec![false; height.len()];
    let mut layer: Vec<usize> = Vec::new();
    for k in 0..height.len() {
        if height[k].is_none() && neighbours(k).any(|n| height[n].is_some()) {
            queued[k] = true;
            layer.push(k);
        }
    }
    while !layer.is_empty() {
        let values: Vec<f64> = layer
            .iter()
            .map(|&k| {
                let (mut sum, mut cnt) = (0.0, 0);
                for h in neighbours(k).filter_map(|n| height[n]) {
                    sum += h;
                    cnt += 1;
                }
                sum / cnt as f64
            })
            .collect();
        for (&k, h) in layer.iter().zip(values) {
            height[k] = Some(h);
        }
        let mut next = Vec::new();
        for &k in &layer {
            for n in neighbours(k) {
                if height[n].is_none() && !queued[n] {
                    queued[n] = true;
                    next.push(n);
                }
            }
        }
        layer = next;
    }
    height.iter().all(Option::is_some)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Interpolates f at the nodes of a unit grid and evaluates at s.
    fn interp(
        grid_n: usize,
        f: impl Fn(f64, f64) -> f64,
        s: [f64; 2],
    ) -> (f64, [f64; 2], [f64; 3]) {
        let g = HeightGrid::from_fn(
            (Vec3::zeros(), Vec3::x(), Vec3::z(), Vec3::y()),
            (grid_n, grid_n),
            1.0,
            &f,
        );
        let st = g.stencil(s);
        let (mut v, mut d, mut h) = (0.0, [0.0; 2], [0.0; 3]);
        for a in 0..WIDTH {
            for b in 0..WIDTH {
                let p = g.points[g.index(st.first[0] + a, st.first[1] + b)];
                let (w, dw, hw) = st.weight(a, b);
                v += w * p.y;
                d = [d[0] + dw[0] * p.y, d[1] + dw[1] * p.y];
                h = [h[0] + hw[0] * p.y, h[1] + hw[1] * p.y, h[2] + hw[2] * p.y];
            }
        }
        (v, d, h)
    }

    #[test]
    fn reproduces_quadratics_with_their_derivatives_everywhere_including_the_border() {
        let f = |x: f64, z: f64| 0.3 * x * x - 0.2 * x * z + 0.7 * z * z + 1.5 * x - 2.0 * z + 4.0;
        for s in [
            [0.0, 0.0],
            [0.3, 2.7],
            [4.5, 1.25],
            [6.0, 6.0],
            [5.9, 0.1],
            [2.0, 3.0],
        ] {
            let (v, d, h) = interp(7, f, s);
            let (x, z) = (s[0], s[1]);
            assert!((v - f(x, z)).abs() < 1e-12, "{s:?}: {v} vs {}", f(x, z));
            assert!(
                (d[0] - (0.6 * x - 0.2 * z + 1.5)).abs() < 1e-12
                    && (d[1] - (-0.2 * x + 1.4 * z - 2.0)).abs() < 1e-12,
                "{s:?}: {d:?}"
            );
            assert!(
                (h[0] - 0.6).abs() < 1e-12
                    && (h[1] + 0.2).abs() < 1e-12
                    && (h[2] - 1.4).abs() < 1e-12,
                "{s:?}: {h:?}"
            );
        }
    }

    #[test]
    fn is_c2_across_cell_boundaries() {
        let f = |x: f64, z: f64| (0.9 * x).sin() * (0.4 * z).cos();
        for s in [[2.0, 1.5], [3.0, 4.0], [1.0, 6.0]] {
            let eps = 1e-9;
            let (_, d_lo, h_lo) = interp(8, f, [s[0] - eps, s[1]]);
            let (_, d_hi, h_hi) = interp(8, f, [s[0] + eps, s[1]]);
            assert!(
                (d_lo[0] - d_hi[0]).abs() < 1e-7 && (d_lo[1] - d_hi[1]).abs() < 1e-7,
                "{d_lo:?} {d_hi:?}"
            );
            for k in 0..3 {
                assert!(
                    (h_lo[k] - h_hi[k]).abs() < 1e-6,
                    "{s:?}: Hessian {h_lo:?} vs {h_hi:?}"
                );
            }
        }
    }

    #[test]
    fn reproduces_cubics_inside() {
        let f = |x: f64, z: f64| 0.05 * x * x * x - 0.1 * x * z * z + 0.02 * z * z * z + x * z;
        for s in [[2.3, 3.7], [4.5, 4.25], [3.0, 2.0]] {
            let (v, _, _) = interp(9, f, s);
            assert!(
                (v - f(s[0], s[1])).abs() < 1e-12,
                "{s:?}: {v} vs {}",
                f(s[0], s[1])
            );
        }
    }

    #[test]
    fn samples_a_mesh_at_its_vertices_and_extends_beyond_the_outline() {
        // a triangle-strip plane y = 0.01 + 0.1 x over [0, 5] × [0, 5] mm (u = x, v = −z … any)
        let h = 1e-3;
        let mut m = TriMesh {
            vertices: vec![],
            faces: vec![],
        };
        for i in 0..=5 {
            for k in 0..=5 {
                let (x, z) = (i as f64 * h, k as f64 * h);
                m.vertices.push(Vec3::new(x, 0.01 + 0.1 * x, z));
            }
        }
        for i in 0..5u32 {
            for k in 0..5u32 {
                let (a, b, c, d) = (
                    i * 6 + k,
                    (i + 1) * 6 + k,
                    (i + 1) * 6 + k + 1,
                    i * 6 + k + 1,
                );
                m.faces.push([a, c, b]);
                m.faces.push([a, d, c]);
            }
        }
        let g = HeightGrid::from_mesh(&m, &Vec3::y(), 1e-3).unwrap();
        assert_eq!((g.nu, g.nv), (6, 6));
        assert!(g.outside.iter().all(|o| !o));
        for p in &g.points {
            assert!((p.y - (0.01 + 0.1 * p.x)).abs() < 1e-15, "{p:?}");
        }
        // too coarse a grid is refused with the reason
        let err = HeightGrid::from_mesh(&m, &Vec3::y(), 2e-3).unwrap_err();
        assert!(err.contains("grid_mm"), "{err}");
        // a mesh facing away is refused
        assert!(HeightGrid::from_mesh(&m, &(-Vec3::y()), 1e-3).is_err());
        // drop one corner triangle pair: the uncovered node is extended and flagged
        m.faces.drain(0..2);
        let g = HeightGrid::from_mesh(&m, &Vec3::y(), 1e-3).unwrap();
        assert_eq!(g.outside.iter().filter(|o| **o).count(), 1);
    }

    /// The outline's extension equals the direct layer-by-layer rule (every uncovered node
    /// recomputed from the whole previous layer) bit for bit, on random coverings.
    #[test]
    fn the_outline_extension_matches_the_direct_rule() {
        fn direct(height: &mut [Option<f64>], nu: usize, nv: usize) -> bool {
            while height.iter().any(|h| h.is_none()) {
                let prev = height.to_vec();
                let mut changed = false;
                for i in 0..nu {
                    for j in 0..nv {
                        if prev[i * nv + j].is_some() {
                            continue;
                        }
                        let (mut sum, mut cnt) = (0.0, 0);
                        for (di, dj) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
                            let (a, b) = (i as i64 + di, j as i64 + dj);
                            if a >= 0 && b >= 0 && (a as usize) < nu && (b as usize) < nv {
                                if let Some(h) = prev[a as usize * nv + b as usize] {
                                    sum += h;
                                    cnt += 1;
                                }
                            }
                        }
                        if cnt > 0 {
                            height[i * nv + j] = Some(sum / cnt as f64);
                            changed = true;
                        }
                    }
                }
                if !changed {
                    return false;
                }
            }
            true
        }
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 33) as f64 / (1u64 << 31) as f64
        };
        for case in 0..40 {
            let (nu, nv) = (3 + case % 7, 2 + (case * 5) % 11);
            let density = [0.02, 0.2, 0.7][case % 3];
            let grid: Vec<Option<f64>> = (0..nu * nv)
                .map(|_| (rand() < density).then(|| rand() * 10.0 - 5.0))
                .collect();
            let (mut a, mut b) = (grid.clone(), grid);
            let ok = extend_outline(&mut a, nu, nv);
            assert_eq!(ok, direct(&mut b, nu, nv), "case {case}");
            if ok {
                let bits =
                    |g: &[Option<f64>]| g.iter().map(|h| h.unwrap().to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a), bits(&b), "case {case}");
            }
        }
    }

    /// A grid finer than the budget allows is refused before it is allocated, with the count
    /// and the way out.
    #[test]
    fn a_grid_beyond_the_budget_is_refused() {
        let m = crate::geometry::primitives::box_mesh(Vec3::new(0.08, 0.02, 0.06));
        let e = HeightGrid::from_mesh(&m, &Vec3::y(), 1e-12).unwrap_err();
        assert!(e.contains("80.0 × 60.0 mm) at 1.000e-9 mm spans 4.800e21 grid nodes; at most 4e6: take a larger grid_mm"), "{e}");
        let e = HeightGrid::from_mesh(&m, &Vec3::y(), 0.0).unwrap_err();
        assert!(e.contains("at most 4e6"), "{e}");
        // 0.03 mm is 5.3 M nodes, over; 0.04 mm is 2001 × 1501 = 3.0 M, within
        assert!(HeightGrid::from_mesh(&m, &Vec3::y(), 0.03e-3).is_err());
        let g = HeightGrid::from_mesh(&m, &Vec3::y(), 0.04e-3).unwrap();
        assert_eq!(g.nu * g.nv, 2001 * 1501);
    }
}
