//! Mesh contact against a brute force, on the meshes users bring: a condyle whose articular
//! surface is closed by a fan of long, thin triangles from its boundary loop to one apex on
//! the flexion axis (as some exporters write it), pressed into an open insert surface at
//! poses across the flexion range. The elastic-foundation force must equal the sum of the law
//! over every element, each against every triangle (nearest point, inside by the winding
//! number), to 1e-9; nanometre vertex noise must move it as it moves the brute force.

mod common;
use common::free;
use genu_core::force::contact_ef::{foundation_modulus, FoundationContact};
use genu_core::force::ContactPair;
use genu_core::geometry::implant::{ImplantParams, Side};
use genu_core::geometry::mesh::TriMesh;
use genu_core::geometry::query::MeshSdf;
use genu_core::geometry::target::Target;
use genu_core::math::{exp_so3, Mat3, Vec3};
use genu_core::mech::{Body, BodyId, BodyState, Loads, Motion, Pose, System};
use genu_core::mech::{EvalOptions, Workspace};
use std::sync::Arc;

fn coarse() -> ImplantParams {
    ImplantParams::coarse()
}

fn fan_closed_condyle(p: &ImplantParams, side: Side) -> TriMesh {
    let m = p.fan_closed_condyle(side);
    m.check_closed(std::path::Path::new("fan")).unwrap();
    m
}

fn open_insert(p: &ImplantParams, side: Side) -> TriMesh {
    p.insert_surface(side)
}

/// The distance from `p` to the triangle `abc` (plane where `p` projects inside, else the
/// nearest edge).
fn triangle_distance(p: &Vec3, [a, b, c]: [Vec3; 3]) -> f64 {
    let segment = |u: &Vec3, v: &Vec3| {
        let d = v - u;
        let t = ((p - u).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
        (p - (u + d * t)).norm()
    };
    let edges = segment(&a, &b).min(segment(&b, &c)).min(segment(&c, &a));
    let n = (b - a).cross(&(c - a)).normalize();
    let q = p - n * (p - a).dot(&n);
    let inside = [(a, b), (b, c), (c, a)]
        .iter()
        .all(|(u, v)| (v - u).cross(&(q - u)).dot(&n) >= 0.0);
    if inside {
        (p - q).norm().min(edges)
    } else {
        edges
    }
}

/// The winding number of the closed mesh around `p` (1 inside, 0 outside): the triangles'
/// solid angles (Van Oosterom & Strackee) over 4π.
fn winding_number(m: &TriMesh, p: &Vec3) -> f64 {
    let mut total = 0.0;
    for f in 0..m.faces.len() {
        let [a, b, c] = m.tri(f).map(|v| v - p);
        let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
        let num = a.dot(&b.cross(&c));
        let den = la * lb * lc + a.dot(&b) * lc + b.dot(&c) * la + c.dot(&a) * lb;
        total += 2.0 * num.atan2(den);
    }
    total / (4.0 * std::f64::consts::PI)
}

/// The foundation force by brute force: every element's depth (the nearest point over all
/// triangles, positive inside) times its stiffness, summed over the elements inside.
fn brute_force(target: &TriMesh, centres: &[Vec3], areas: &[f64], modulus: f64) -> f64 {
    let (lo, hi) = target.bounding_box().unwrap();
    let mut total = 0.0;
    for (c, a) in centres.iter().zip(areas) {
        // outside the box is outside the solid
        if (0..3).any(|k| c[k] < lo[k] || c[k] > hi[k]) {
            continue;
        }
        let w = winding_number(target, c);
        assert!(
            (w - w.round()).abs() < 1e-6 && (w.round() == 0.0 || w.round() == 1.0),
            "the target is not a simple closed solid at {c:?}: winding number {w}"
        );
        if w < 0.5 {
            continue;
        }
        let d = (0..target.faces.len())
            .map(|f| triangle_distance(c, target.tri(f)))
            .fold(f64::INFINITY, f64::min);
        total += modulus * a * d;
    }
    total
}

/// The insert's elements (faces facing up), in its frame.
fn elements(insert: &TriMesh) -> (Vec<Vec3>, Vec<f64>) {
    let (mut centres, mut areas) = (Vec::new(), Vec::new());
    for t in 0..insert.faces.len() {
        let [a, b, c] = insert.tri(t);
        let cr = (b - a).cross(&(c - a));
        if cr.normalize().dot(&Vec3::y()) > 0.5 {
            centres.push((a + b + c) / 3.0);
            areas.push(0.5 * cr.norm());
        }
    }
    (centres, areas)
}

/// The contact's force with the condyle (fixed, its mesh in its frame) and the insert at
/// `insert_pose`.
fn genu_force(
    target: &TriMesh,
    centres: &[Vec3],
    areas: &[f64],
    modulus: f64,
    insert_pose: Pose,
) -> f64 {
    let c = FoundationContact::new(
        ContactPair {
            name: "ef".into(),
            body_a: BodyId(1),
            body_b: BodyId(0),
        },
        centres.to_vec(),
        areas.to_vec(),
        modulus,
        Target::Mesh(Arc::new(MeshSdf::new(target.clone(), 30.0))),
        Vec3::zeros(),
    );
    let femur = Body {
        name: "femur".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    };
    let sys = System::new(
        vec![femur, free("insert", 0.1, 1e-4)],
        vec![Box::new(c)],
        vec![],
    );
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(insert_pose),
    ];
    let mut ws = Workspace::new(&sys);
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    sys.evaluate(
        &mut ws,
        &states,
        EvalOptions::QUASI_STATIC,
        &mut loads,
        &mut out,
    );
    out[0]
}

/// The insert (tibia frame) at flexion `theta_deg` about the flexion axis, shifted
/// `shift_mm` medially and pushed `push_mm` proximally into the condyle from where it first
/// touches (found with the condyle's distance query: only the pose comes from it).
fn insert_pose(
    p: &ImplantParams,
    condyle: &MeshSdf,
    centres: &[Vec3],
    theta_deg: f64,
    push_mm: f64,
    shift_mm: f64,
) -> Pose {
    let (cx, cy) = p.distal_centre();
    let axis_point = Vec3::new(cx, cy, 0.0) * 1e-3;
    let r = exp_so3(&(Vec3::z() * -theta_deg.to_radians()));
    let at = |lift: f64| {
        let at_zero = Vec3::new(0.0, lift, shift_mm * 1e-3);
        Pose {
            r,
            p: axis_point + r * (at_zero - axis_point),
        }
    };
    // the deepest element's depth at a lift; lift until it is zero
    let depth = |lift: f64| {
        let pose = at(lift);
        centres
            .iter()
            .filter_map(|c| condyle.query(&pose.apply(c), 0.05, None, false))
            .map(|q| -q.flat)
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let (mut lo, mut hi) = (-0.08, 0.0);
    assert!(
        depth(lo) < 0.0 && depth(hi) > 0.0,
        "test setup at {theta_deg}°"
    );
    for _ in 0..32 {
        let mid = 0.5 * (lo + hi);
        if depth(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    at(lo + push_mm * 1e-3)
}

#[test]
fn foundation_force_on_a_fan_closed_condyle_equals_the_brute_force() {
    let p = coarse();
    let modulus = foundation_modulus(648e6, 0.46, 0.010);
    for side in [Side::Medial, Side::Lateral] {
        let condyle = fan_closed_condyle(&p, side);
        let n_articular = condyle.faces.len();
        assert!((700..1100).contains(&n_articular), "{n_articular} faces");
        let (centres, areas) = elements(&open_insert(&p, side));
        let sdf = MeshSdf::new(condyle.clone(), 30.0);
        let mut loaded = 0;
        for k in 0..24 {
            let theta = 5.0 + 105.0 * k as f64 / 23.0;
            let push = 0.05 + 0.3 * ((k * 7) % 5) as f64 / 4.0;
            let shift = 0.6 * (((k * 3) % 5) as f64 / 2.0 - 1.0);
            let pose = insert_pose(&p, &sdf, &centres, theta, push, shift);
            let world = |c: &Vec3| pose.apply(c);
            let placed: Vec<Vec3> = centres.iter().map(world).collect();
            let brute = brute_force(&condyle, &placed, &areas, modulus);
            let genu = genu_force(&condyle, &centres, &areas, modulus, pose);
            if brute > 1.0 {
                loaded += 1;
            }
            assert!(
                (genu - brute).abs() <= 1e-9 * brute.max(1.0),
                "{side:?} at {theta:.1}°, {push:.2} mm in: genu {genu} N, brute force {brute} N"
            );
        }
        assert!(loaded >= 18, "{side:?}: only {loaded} of 24 poses loaded");
    }
}

/// ±2 nm of vertex noise (an OBJ written in metres and read as f32 rounds by ≈ 1 nm) moves
/// the force as it moves the brute force: the two changes agree to 1 mN.
#[test]
fn nanometre_noise_moves_the_force_only_as_the_geometry_does() {
    let p = coarse();
    let modulus = foundation_modulus(648e6, 0.46, 0.010);
    let side = Side::Lateral;
    let condyle = fan_closed_condyle(&p, side);
    let (centres, areas) = elements(&open_insert(&p, side));
    let sdf = MeshSdf::new(condyle.clone(), 30.0);
    let mut seed = 7u64;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * 2e-9
    };
    for (k, theta) in [10.0, 35.0, 60.0, 75.0].into_iter().enumerate() {
        let pose = insert_pose(&p, &sdf, &centres, theta, 0.05 + 0.05 * k as f64, 0.3);
        let placed: Vec<Vec3> = centres.iter().map(|c| pose.apply(c)).collect();
        let clean = (
            genu_force(&condyle, &centres, &areas, modulus, pose),
            brute_force(&condyle, &placed, &areas, modulus),
        );
        for _ in 0..3 {
            let mut noisy = condyle.clone();
            for v in &mut noisy.vertices {
                *v += Vec3::new(noise(), noise(), noise());
            }
            let genu = genu_force(&noisy, &centres, &areas, modulus, pose);
            let brute = brute_force(&noisy, &placed, &areas, modulus);
            assert!(
                ((genu - clean.0) - (brute - clean.1)).abs() < 1e-3,
                "at {theta}°: genu moved {} N, the brute force {} N (of {} N)",
                genu - clean.0,
                brute - clean.1,
                clean.1
            );
        }
    }
}

/// Random meshes of the same kind: fan-closed condyles of random coarseness (4–12° profile
/// steps, 6–16 coronal segments, 100–130° posterior ends) with up to 1 µm of vertex noise,
/// each at random poses over the flexion range: the foundation force equals the brute force to
/// 1e-9 (the mesh stays a simple solid: the brute force's winding numbers check it).
#[test]
fn foundation_force_on_random_fan_closed_meshes_equals_the_brute_force() {
    let modulus = foundation_modulus(648e6, 0.46, 0.010);
    let mut seed = 99u64;
    let mut rand = move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for case in 0..10 {
        let p = ImplantParams {
            profile_step_deg: 4.0 + 8.0 * rand(),
            coronal_segments: 6 + (10.0 * rand()) as usize,
            edge_radius: 0.0,
            edge_segments: 0,
            posterior_angle: 100.0 + 30.0 * rand(),
            ..ImplantParams::default()
        };
        let side = if case % 2 == 0 {
            Side::Medial
        } else {
            Side::Lateral
        };
        let mut condyle = fan_closed_condyle(&p, side);
        let amplitude = 1e-6 * rand();
        for v in &mut condyle.vertices {
            *v += Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5) * 2.0 * amplitude;
        }
        let (centres, areas) = elements(&open_insert(&p, side));
        let sdf = MeshSdf::new(condyle.clone(), 30.0);
        for _ in 0..4 {
            let theta = 5.0 + 85.0 * rand();
            let push = 0.02 + 0.25 * rand();
            let shift = 1.0 * (rand() - 0.5);
            let pose = insert_pose(&p, &sdf, &centres, theta, push, shift);
            let placed: Vec<Vec3> = centres.iter().map(|c| pose.apply(c)).collect();
            let brute = brute_force(&condyle, &placed, &areas, modulus);
            let genu = genu_force(&condyle, &centres, &areas, modulus, pose);
            assert!(
                (genu - brute).abs() <= 1e-9 * brute.max(1.0),
                "case {case} ({:.1}° steps, {} segments, {:.2} µm noise) at {theta:.1}°: genu {genu} N, brute force {brute} N",
                p.profile_step_deg,
                p.coronal_segments,
                amplitude * 1e6
            );
        }
    }
}

/// The mesh contacts' model (`assets/models/tka_meshes.toml`: fan-closed condyle meshes on
/// open insert surfaces, the elastic foundation) flexes 5–110° on the quasi-static solver and
/// agrees with the same implant on the built-in meshes (the shipped model on the foundation
/// law): every compartment force within 4 N (measured 2.5 N), the internal rotation within
/// 0.5° (0.23°) — the two differ only by their facets.
#[test]
fn the_mesh_model_agrees_with_the_built_in_meshes() {
    use genu_core::model::Model;
    use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let load = |text: &str, name: &str| {
        let m = Model::from_str(text, name, &dir).unwrap();
        let opts = FlexionOptions::from_model(&m, Solver::QuasiStatic);
        run(&m, &opts).unwrap()
    };
    let meshes = load(
        &std::fs::read_to_string(dir.join("tka_meshes.toml")).unwrap(),
        "tka_meshes.toml",
    );
    let shipped = std::fs::read_to_string(dir.join("tka_balancing.toml")).unwrap();
    let built_in = load(
        &genu_core::model::variants::on_foundation(&shipped).unwrap(),
        "tka_balancing.toml",
    );
    assert_eq!(meshes.rows.len(), 106);
    for (col, tol) in [
        ("medial_contact_N", 4.0),
        ("lateral_contact_N", 4.0),
        ("internal_rotation_deg", 0.5),
    ] {
        let (a, b) = (meshes.column(col).unwrap(), built_in.column(col).unwrap());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.unwrap() - y.unwrap()).abs())
            .fold(0.0, f64::max);
        assert!(worst <= tol, "{col}: {worst} apart (at most {tol})");
    }
    // contact on both compartments throughout
    for col in ["medial_contact_N", "lateral_contact_N"] {
        let least = meshes
            .column(col)
            .unwrap()
            .into_iter()
            .map(|x| x.unwrap())
            .fold(f64::MAX, f64::min);
        assert!(least > 5.0, "{col} falls to {least} N");
    }
}
