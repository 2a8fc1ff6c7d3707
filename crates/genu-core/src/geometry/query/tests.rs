//! Tests of the spatial queries against closed forms, brute force and parry.
use super::bvh::hierarchy;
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
                        // and the faces' own bound near the face the point started from,
                        // where its closest point lies within SLACK_NEAR of that face
                        if (q.closest - x).norm() <= SLACK_NEAR {
                            let near = sdf.near_slack(i as u32, q.flat);
                            assert!(
                                (q.sd - q.flat).abs() <= near && near <= slack,
                                "{name}, face {i}, h {h}: {:.3e} against near slack {near:.3e}",
                                (q.sd - q.flat).abs()
                            );
                        }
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
            ((p - q).norm() - dp).abs() < 1e-9,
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

/// A sliver 655 m long and a few millimetres wide (a mutated tray from the fuzzer): the
/// closest point of the hierarchy's search is the exact one (computed in rationals:
/// 3.4700570619545282 mm), where the general triangle routine put it 3.883 mm away.
#[test]
fn a_sliver_s_closest_point_is_exact() {
    let a = Vec3::new(0.0, 655.36, 0.0);
    let b = Vec3::new(0.006761480808258057, -0.04, 0.0018117330074310302);
    let c = Vec3::new(0.006062178134918213, -0.04, 0.0035);
    let p = Vec3::new(0.0, 327.66, 0.0);
    assert!(is_sliver(&a, &b, &c));
    let (q, f) = closest_on_sliver(&p, &a, &b, &c);
    assert_eq!(f, Feature::Face);
    let exact = 0.0034700570619545282;
    assert!(((p - q).norm() - exact).abs() < 1e-15, "{}", (p - q).norm());
    let mesh = TriMesh {
        vertices: vec![a, b, c],
        faces: vec![[0, 1, 2]],
    };
    let sdf = MeshSdf::new(mesh, 30.0);
    let (_, q, _) = sdf.closest(&p, f64::INFINITY, None).unwrap();
    assert!(((p - q).norm() - exact).abs() < 1e-15);
}

/// A fan of slivers 500 m long in the plane z = 0 (aspect 10⁵ to 10⁹ around a hub), queried
/// above points of them and beside their first edge (along `dir` exactly), where the
/// distance is known: the height above an inside point, √(h² + s²) beside the edge. Agreed to
/// 1e-12 m, ten ulps of the coordinates (the general triangle routine was off by up to
/// 0.13 m).
#[test]
fn slivers_give_the_analytic_distance() {
    let (len, mut vertices, mut faces) = (500.0, vec![Vec3::zeros()], Vec::new());
    let mut blades = Vec::new();
    for k in 0..12u32 {
        let angle = 0.3 + k as f64 * 0.5;
        let width = 10f64.powi(-(2 + (k as i32 % 5))) * 0.5;
        let dir = Vec3::new(angle.cos(), angle.sin(), 0.0);
        let side = Vec3::new(-angle.sin(), angle.cos(), 0.0);
        vertices.push(dir * len);
        vertices.push(dir * len + side * width);
        faces.push([0, 2 * k + 1, 2 * k + 2]);
        blades.push((dir, side, width));
    }
    let m = TriMesh { vertices, faces };
    let sdf = MeshSdf::new(m.clone(), 30.0);
    for i in 0..600 {
        let (dir, side, width) = blades[i % blades.len()];
        let t = i as f64 * 0.61;
        let f = 0.05 + 0.9 * (0.5 + 0.5 * t.sin());
        // across the blade at fraction f: 0 on the first edge, f·width on the second
        let across = if i % 2 == 0 { 0.5 } else { -0.7 } * f * width;
        let h = width * 2.0 * (1.1 * t).sin();
        let p = dir * (len * f) + side * across + Vec3::z() * h;
        let exact = if across > 0.0 {
            h.abs()
        } else {
            (h * h + across * across).sqrt()
        };
        let (_, q, _) = sdf.closest(&p, f64::INFINITY, None).unwrap();
        assert!(
            ((p - q).norm() - exact).abs() < 1e-12,
            "{i}: {} vs {exact} (width {width})",
            (p - q).norm()
        );
    }
}

/// Two faces back to back (a sheet both ways, a fuzzer's mesh): their normals cancel at
/// every vertex and edge, and a query there still has a unit normal, not a NaN.
#[test]
fn back_to_back_faces_have_finite_normals() {
    let m = TriMesh {
        vertices: vec![Vec3::zeros(), Vec3::x(), Vec3::y()],
        faces: vec![[0, 1, 2], [0, 2, 1]],
    };
    let sdf = MeshSdf::new(m, 30.0);
    for p in [
        Vec3::zeros(),
        Vec3::new(0.5, 0.0, 0.0),
        Vec3::new(-1.0, -1.0, 0.0),
    ] {
        for smooth in [false, true] {
            let q = sdf.query(&p, f64::INFINITY, None, smooth).unwrap();
            assert!(
                q.sd.is_finite() && (q.normal.norm() - 1.0).abs() < 1e-12,
                "{p:?}: {q:?}"
            );
        }
    }
}

/// "On the feature" is relative to the mesh's size: on a mesh 30 nm across (a fuzzer's, in
/// mm read as m) a point 4.5e-16 m off an edge is that far, not on it.
#[test]
fn a_tiny_mesh_keeps_its_small_distances() {
    let s = 3e-8;
    let m = TriMesh {
        vertices: vec![Vec3::zeros(), Vec3::x() * s, Vec3::y() * s],
        faces: vec![[0, 1, 2], [0, 2, 1]],
    };
    let sdf = MeshSdf::new(m, 30.0);
    let p = Vec3::new(0.5 * s, -4.5e-16, 0.0);
    let q = sdf.query(&p, f64::INFINITY, None, false).unwrap();
    assert!((q.flat.abs() - 4.5e-16).abs() < 1e-22, "{q:?}");
}

/// Inside a faceted sphere (0.9 mm facets, 50 µm deep, where the distance's gradient is the
/// closest face's normal and turns by the facets' angle, ≈ 2.3°, where the closest face
/// changes) the interpolated normal stays within 2e-3 rad of the sphere's radial direction
/// (the facets' angle squared over 8 is 1.4e-3), turns by less than 3e-4 rad between points
/// 1 µm apart (a hundredth of the gradient's turn), and its derivative matches central
/// differences (10 nm) wherever both neighbours keep the closest feature; 50 µm outside, over
/// edges and vertices, the same.
#[test]
fn the_interpolated_normal_is_continuous_and_has_its_derivative() {
    let r = 0.022;
    let sdf = MeshSdf::new(ellipsoid_mesh(Vec3::repeat(r), 30, 60), 60.0);
    let (a, b) = (
        Vec3::new(0.3, 0.9, 0.2).normalize(),
        Vec3::new(-0.2, 0.8, 0.5).normalize(),
    );
    let (mut checked, mut worst_turn, mut gradient_turn) = (0usize, 0.0f64, 0.0f64);
    for h in [-50e-6, 50e-6] {
        let mut prev: Option<(Vec3, Vec3)> = None;
        for i in 0..=20_000 {
            let t = i as f64 / 20_000.0;
            let dir = (a * (1.0 - t) + b * t).normalize();
            let p = dir * (r + h);
            let q = sdf.query(&p, 2e-3, None, false).unwrap();
            let (n, dn) = sdf.interpolated_normal(&q);
            assert!((n - dir).norm() < 2e-3, "{:?} at {h} m, t {t}", q.feature);
            if let Some((n0, g0)) = prev {
                worst_turn = worst_turn.max((n - n0).norm());
                gradient_turn = gradient_turn.max((q.normal - g0).norm());
            }
            prev = Some((n, q.normal));
            if i % 97 == 0 {
                let e = 1e-8;
                for d in 0..3 {
                    let mut dp = Vec3::zeros();
                    dp[d] = e;
                    let (qp, qm) = (
                        sdf.query(&(p + dp), 2e-3, None, false).unwrap(),
                        sdf.query(&(p - dp), 2e-3, None, false).unwrap(),
                    );
                    if (qp.face, qp.feature) != (q.face, q.feature)
                        || (qm.face, qm.feature) != (q.face, q.feature)
                    {
                        continue;
                    }
                    let col = (sdf.interpolated_normal(&qp).0 - sdf.interpolated_normal(&qm).0)
                        / (2.0 * e);
                    assert!(
                        (col - dn.column(d)).norm() < 1e-4 * (1.0 + dn.norm()),
                        "column {d} at {:?}: {col:?} against {:?}",
                        q.feature,
                        dn.column(d)
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 400, "{checked} derivative checks");
    assert!(
        gradient_turn > 0.03,
        "the gradient turned by {gradient_turn}"
    );
    // the closest point's jump across a medial plane inside, 2 h tan(θ/2) ≈ 5 µm, over the
    // radius: 2.3e-4 measured
    assert!(
        worst_turn < 3e-4 && worst_turn < gradient_turn / 100.0,
        "the interpolated normal turned by {worst_turn}, the gradient by {gradient_turn}"
    );
}

/// A fine sphere beside a coarse one in one mesh: the whole mesh's slack is the coarse
/// facets', the fine sphere's faces' near slack their own (what a CAD surface with a few long
/// facets gets: its other faces keep their own bound).
#[test]
fn the_near_slack_is_the_faces_own_away_from_coarse_facets() {
    let fine = ellipsoid_mesh(Vec3::repeat(0.022), 90, 180);
    let mut both = fine.clone();
    let mut coarse = ellipsoid_mesh(Vec3::repeat(0.022), 12, 24);
    for v in &mut coarse.vertices {
        *v += Vec3::new(0.06, 0.0, 0.0);
    }
    both.append(&coarse);
    let (alone, sdf) = (MeshSdf::new(fine.clone(), 30.0), MeshSdf::new(both, 30.0));
    let whole = sdf.smooth_slack(0.0);
    assert!(whole > 20.0 * alone.smooth_slack(0.0), "{whole}");
    for f in 0..fine.faces.len() as u32 {
        assert_eq!(sdf.near_slack(f, 0.0), alone.near_slack(f, 0.0));
        assert!(alone.near_slack(f, 0.0) <= alone.smooth_slack(0.0));
    }
    // the coarse sphere's faces: up to the whole mesh's
    let coarse_most = (fine.faces.len()..sdf.mesh().faces.len())
        .map(|f| sdf.near_slack(f as u32, 0.0))
        .fold(0.0, f64::max);
    assert_eq!(coarse_most, whole);
}
