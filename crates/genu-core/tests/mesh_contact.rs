//! Mesh contact against a brute force, on the meshes users bring: a condyle whose articular
//! surface is closed by a fan of long, thin triangles from its boundary loop to one apex on
//! the flexion axis (as some exporters write it), pressed into an open insert surface at
//! poses across the flexion range. The elastic-foundation force must equal the sum of the law
//! over every element, each against every triangle (nearest point, inside by the winding
//! number), to 1e-9; so must the sampled Hertz force, its nodes' depths measured on their
//! nearest triangle over all and the interpolated depth's local maxima found from starts in
//! every cell; nanometre vertex noise must move either as it moves the brute force.

mod common;
use common::free;
use genu_core::force::contact_ef::{foundation_modulus, FoundationContact, MeshDistance};
use genu_core::force::contact_hertz::{HertzContact, HertzParams};
use genu_core::force::{ContactPair, ForceElement};
use genu_core::geometry::height_grid::{HeightGrid, WIDTH};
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

/// The foundation force by brute force: every element's depth (positive inside) times its
/// stiffness, summed over the elements inside. `Flat`: the distance to the nearest point over
/// all triangles, inside by the winding number. `Smooth`: the smooth law measured on the
/// nearest triangle over all ([`MeshSdf::query_face`]; the first of equals), its side checked
/// against the winding number wherever it is clear of the surface by more than 1 nm.
fn brute_force(
    target: &TriMesh,
    centres: &[Vec3],
    areas: &[f64],
    modulus: f64,
    distance: MeshDistance,
) -> f64 {
    let (lo, hi) = target.bounding_box().unwrap();
    let sdf = (distance == MeshDistance::Smooth).then(|| MeshSdf::new(target.clone(), 30.0));
    let mut total = 0.0;
    for (c, a) in centres.iter().zip(areas) {
        // outside the box grown by a millimetre is more than the smooth slack outside
        if (0..3).any(|k| c[k] < lo[k] - 1e-3 || c[k] > hi[k] + 1e-3) {
            continue;
        }
        let (mut d, mut face) = (f64::INFINITY, 0);
        for f in 0..target.faces.len() {
            let df = triangle_distance(c, target.tri(f));
            if df < d {
                (d, face) = (df, f);
            }
        }
        let w = winding_number(target, c);
        assert!(
            (w - w.round()).abs() < 1e-6 && (w.round() == 0.0 || w.round() == 1.0),
            "the target is not a simple closed solid at {c:?}: winding number {w}"
        );
        if w < 0.5 && d > 1e-3 {
            // outside by more than any slack
            continue;
        }
        let depth = match &sdf {
            None if w < 0.5 => continue,
            None => d,
            Some(sdf) => {
                let q = sdf.query_face(c, face as u32, true);
                if q.flat.abs() > 1e-9 {
                    assert_eq!(w > 0.5, q.flat < 0.0, "the side at {c:?} disagrees");
                }
                -q.sd
            }
        };
        total += modulus * a * depth.max(0.0);
    }
    total
}

/// Uniform numbers in [0, 1) from a 64-bit linear congruential generator seeded with `seed`
/// (Knuth's MMIX constants; the top 53 bits).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut state = seed;
    move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A fan-closed condyle of random coarseness — 4–12° profile steps, 6–16 coronal segments,
/// sharp edges, the posterior arc to 100–130° — medial for even `case`s, with up to 1 µm of
/// vertex noise: (its implant, side, mesh, the noise's amplitude in m).
fn random_fan_closed_condyle(
    rand: &mut impl FnMut() -> f64,
    case: usize,
) -> (ImplantParams, Side, TriMesh, f64) {
    let p = ImplantParams {
        profile_step_deg: 4.0 + 8.0 * rand(),
        coronal_segments: 6 + (10.0 * rand()) as usize,
        edge_radius: 0.0,
        edge_segments: 0,
        posterior_angle: 100.0 + 30.0 * rand(),
        ..ImplantParams::default()
    };
    let side = if case.is_multiple_of(2) {
        Side::Medial
    } else {
        Side::Lateral
    };
    let mut condyle = fan_closed_condyle(&p, side);
    let amplitude = 1e-6 * rand();
    for v in &mut condyle.vertices {
        *v += Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5) * 2.0 * amplitude;
    }
    (p, side, condyle, amplitude)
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
    distance: MeshDistance,
) -> f64 {
    let c = FoundationContact::new(
        pair(),
        centres.to_vec(),
        areas.to_vec(),
        modulus,
        Target::Mesh(Arc::new(MeshSdf::new(target.clone(), 30.0))),
        Vec3::zeros(),
    )
    .with_distance(distance);
    force_of(Box::new(c), insert_pose)
}

/// The contacts' pair: the insert (body 1) against the condyle (body 0).
fn pair() -> ContactPair {
    ContactPair {
        name: "contact".into(),
        body_a: BodyId(1),
        body_b: BodyId(0),
    }
}

/// The normal force (its first output, N) of `contact` between a fixed condyle (body 0, at
/// the origin) and a free insert (body 1) at `insert_pose`, evaluated quasi-statically.
fn force_of(contact: Box<dyn ForceElement>, insert_pose: Pose) -> f64 {
    let femur = Body {
        name: "femur".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    };
    let sys = System::new(
        vec![femur, free("insert", 0.1, 1e-4)],
        vec![contact],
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
        for distance in [MeshDistance::Flat, MeshDistance::Smooth] {
            let mut loaded = 0;
            for k in 0..24 {
                let theta = 5.0 + 105.0 * k as f64 / 23.0;
                let push = 0.05 + 0.3 * ((k * 7) % 5) as f64 / 4.0;
                let shift = 0.6 * (((k * 3) % 5) as f64 / 2.0 - 1.0);
                let pose = insert_pose(&p, &sdf, &centres, theta, push, shift);
                let world = |c: &Vec3| pose.apply(c);
                let placed: Vec<Vec3> = centres.iter().map(world).collect();
                let brute = brute_force(&condyle, &placed, &areas, modulus, distance);
                let genu = genu_force(&condyle, &centres, &areas, modulus, pose, distance);
                if brute > 1.0 {
                    loaded += 1;
                }
                assert!(
                    (genu - brute).abs() <= 1e-9 * brute.max(1.0),
                    "{side:?}, {distance:?}, at {theta:.1}°, {push:.2} mm in: genu {genu} N, brute force {brute} N"
                );
            }
            assert!(loaded >= 18, "{side:?}: only {loaded} of 24 poses loaded");
        }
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
    let mut rand = lcg(7);
    let mut noise = || (rand() * 2.0 - 1.0) * 2e-9;
    for distance in [MeshDistance::Flat, MeshDistance::Smooth] {
        for (k, theta) in [10.0, 35.0, 60.0, 75.0].into_iter().enumerate() {
            let pose = insert_pose(&p, &sdf, &centres, theta, 0.05 + 0.05 * k as f64, 0.3);
            let placed: Vec<Vec3> = centres.iter().map(|c| pose.apply(c)).collect();
            let clean = (
                genu_force(&condyle, &centres, &areas, modulus, pose, distance),
                brute_force(&condyle, &placed, &areas, modulus, distance),
            );
            for _ in 0..3 {
                let mut noisy = condyle.clone();
                for v in &mut noisy.vertices {
                    *v += Vec3::new(noise(), noise(), noise());
                }
                let genu = genu_force(&noisy, &centres, &areas, modulus, pose, distance);
                let brute = brute_force(&noisy, &placed, &areas, modulus, distance);
                assert!(
                    ((genu - clean.0) - (brute - clean.1)).abs() < 1e-3,
                    "{distance:?} at {theta}°: genu moved {} N, the brute force {} N (of {} N)",
                    genu - clean.0,
                    brute - clean.1,
                    clean.1
                );
            }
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
    let mut rand = lcg(99);
    for case in 0..10 {
        let (p, side, condyle, amplitude) = random_fan_closed_condyle(&mut rand, case);
        let (centres, areas) = elements(&open_insert(&p, side));
        let sdf = MeshSdf::new(condyle.clone(), 30.0);
        for _ in 0..4 {
            let theta = 5.0 + 85.0 * rand();
            let push = 0.02 + 0.25 * rand();
            let shift = 1.0 * (rand() - 0.5);
            let pose = insert_pose(&p, &sdf, &centres, theta, push, shift);
            let placed: Vec<Vec3> = centres.iter().map(|c| pose.apply(c)).collect();
            for distance in [MeshDistance::Flat, MeshDistance::Smooth] {
                let brute = brute_force(&condyle, &placed, &areas, modulus, distance);
                let genu = genu_force(&condyle, &centres, &areas, modulus, pose, distance);
                assert!(
                    (genu - brute).abs() <= 1e-9 * brute.max(1.0),
                    "case {case} ({:.1}° steps, {} segments, {:.2} µm noise), {distance:?}, at {theta:.1}°: genu {genu} N, brute force {brute} N",
                    p.profile_step_deg,
                    p.coronal_segments,
                    amplitude * 1e6
                );
            }
        }
    }
}

/// A flexion of the mesh contacts' model with a helper thread for its contacts (`threads =
/// 2`: the medial compartment evaluated beside the lateral one) gives every value of every row
/// bit for bit as one thread does, on the quasi-static and the dynamic solver.
#[test]
fn a_helper_thread_changes_no_bit_of_a_flexion() {
    use genu_core::model::Model;
    use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let text = std::fs::read_to_string(dir.join("tka_meshes.toml")).unwrap();
    let m = Model::from_str(&text, "tka_meshes.toml", &dir).unwrap();
    assert_eq!(m.system.detached_count(), 2);
    for (solver, end) in [(Solver::QuasiStatic, 110.0), (Solver::Dynamic, 12.0)] {
        let opts = FlexionOptions {
            end_deg: end,
            ..FlexionOptions::from_model(&m, solver)
        };
        let one = run(&m, &opts).unwrap();
        let two = run(&m, &FlexionOptions { threads: 2, ..opts }).unwrap();
        assert_eq!(one.rows.len(), two.rows.len());
        let bits = |r: &genu_core::record::Record| -> Vec<Option<u64>> {
            r.rows
                .iter()
                .flatten()
                .map(|v| v.map(f64::to_bits))
                .collect()
        };
        assert!(bits(&one) == bits(&two), "{solver:?}: the rows differ");
    }
}

/// The mesh contacts' model (`assets/models/tka_meshes.toml`: fan-closed condyle meshes on
/// open insert surfaces, the elastic foundation) flexes 5–110° on the quasi-static solver and
/// agrees with the same implant on the built-in meshes (the shipped model on the foundation
/// law): every compartment force within 2.5 N (measured 0.72 N; 1.55 N with the flat
/// distance), the internal rotation within 0.3° (0.12°) — the two differ only by their facets.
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
        ("medial_contact_N", 2.5),
        ("lateral_contact_N", 2.5),
        ("internal_rotation_deg", 0.3),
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

/// The mesh contacts' model on condyles of the size a coarse CAD export has
/// (`ImplantParams::coarse`: 6° profile steps, 12 coronal segments, sharp edges; ≈ 730
/// triangles a condyle, closed by fans) flexes 5–110° quasi-statically and agrees with the
/// same implant on the built-in meshes: every compartment force within 5 N (measured 0.92 N;
/// 3.3 N with the flat distance), the internal rotation within 0.5° (0.19°; 0.28°). Before
/// each element's force took the
/// component's interpolated normal, Newton stalled on these meshes at 19°.
#[test]
fn coarse_fan_closed_condyles_flex_and_agree_with_the_built_in_meshes() {
    use genu_core::model::Model;
    use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
    let flex = |m: &Model| run(m, &FlexionOptions::from_model(m, Solver::QuasiStatic)).unwrap();
    let dir = std::env::temp_dir().join(format!("genu-coarse-foundation-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = genu_core::model::variants::write_coarse_foundation(&dir).unwrap();
    let coarse = Model::load(&path);
    let _ = std::fs::remove_dir_all(&dir);
    let coarse = flex(&coarse.unwrap());
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let shipped = std::fs::read_to_string(models.join("tka_balancing.toml")).unwrap();
    let text = genu_core::model::variants::on_foundation(&shipped).unwrap();
    let built_in = flex(&Model::from_str(&text, "tka_balancing.toml", &models).unwrap());
    assert_eq!(coarse.rows.len(), 106);
    for (col, tol) in [
        ("medial_contact_N", 5.0),
        ("lateral_contact_N", 5.0),
        ("internal_rotation_deg", 0.5),
    ] {
        let (a, b) = (coarse.column(col).unwrap(), built_in.column(col).unwrap());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x.unwrap() - y.unwrap()).abs())
            .fold(0.0, f64::max);
        assert!(worst <= tol, "{col}: {worst} apart (at most {tol})");
    }
}

// ---- the sampled Hertz contact against a brute force ----

/// The sampled contacts' law here: K 30 000 N/mm^1.5, e 1.5 (no damping: quasi-static).
fn hertz_params() -> HertzParams {
    HertzParams {
        k: 30000.0 * 1000f64.powf(1.5),
        e: 1.5,
        c_max: 0.0,
        d_max: 1e-4,
    }
}

/// The insert surface sampled on a 1 mm grid along its tibial axis.
fn insert_grid(insert: &TriMesh) -> HeightGrid {
    HeightGrid::from_mesh(insert, &Vec3::y(), 1e-3).unwrap()
}

/// The sampled Hertz contact's force with the condyle (fixed) and the insert's grid at
/// `insert_pose`.
fn genu_hertz_force(target: &TriMesh, grid: &HeightGrid, insert_pose: Pose) -> f64 {
    let c = HertzContact::new(
        pair(),
        grid.clone(),
        None,
        Target::Mesh(Arc::new(MeshSdf::new(target.clone(), 30.0))),
        Vec3::zeros(),
        hertz_params(),
        None,
    );
    force_of(Box::new(c), insert_pose)
}

/// Depths beyond this are not resolved by the contact law (m): a node farther outside counts
/// as −10 mm.
const FAR: f64 = 10e-3;
/// The smooth maximum's temperature τ (m) and the window below the deepest peak within which
/// peaks count (40 τ; the law's).
const TAU: f64 = 0.5e-6;
const WINDOW: f64 = 40.0 * TAU;

/// Every grid node's depth g = −sd by brute force: its nearest triangle over all of them
/// (the exact distance of [`triangle_distance`], the first of equals), the law measured on
/// that face ([`MeshSdf::query_face`], smooth), −`FAR` beyond `FAR`. Where a node is within
/// 20 µm of the surface and clear of it by more than 1 nm, its side must agree with the
/// winding number.
fn brute_depths(sdf: &MeshSdf, grid: &HeightGrid, pose: &Pose) -> Vec<f64> {
    let mesh = sdf.mesh();
    grid.points
        .iter()
        .map(|x| {
            let p = pose.apply(x);
            let (mut best, mut face) = (f64::INFINITY, 0);
            for f in 0..mesh.faces.len() {
                let d = triangle_distance(&p, mesh.tri(f));
                if d < best {
                    best = d;
                    face = f;
                }
            }
            if best > FAR {
                return -FAR;
            }
            let q = sdf.query_face(&p, face as u32, true);
            if q.flat.abs() > 1e-9 && q.flat < 20e-6 {
                let inside = winding_number(mesh, &p) > 0.5;
                assert_eq!(
                    inside,
                    q.flat < 0.0,
                    "the sign at {p:?} ({} m) disagrees with the winding number",
                    q.flat
                );
            }
            -q.sd
        })
        .collect()
}

/// The interpolated depth ĝ at grid position `s` (node units): value, gradient and Hessian
/// (uu, uv, vv), from the grid's stencil over the nodes' depths `g`.
fn interpolated(grid: &HeightGrid, g: &[f64], s: [f64; 2]) -> (f64, [f64; 2], [f64; 3]) {
    let st = grid.stencil(s);
    let (mut v, mut d, mut h) = (0.0, [0.0; 2], [0.0; 3]);
    for a in 0..WIDTH {
        for b in 0..WIDTH {
            let gi = g[grid.index(st.first[0] + a, st.first[1] + b)];
            let (w, dw, ddw) = st.weight(a, b);
            v += w * gi;
            for k in 0..2 {
                d[k] += dw[k] * gi;
            }
            for k in 0..3 {
                h[k] += ddw[k] * gi;
            }
        }
    }
    (v, d, h)
}

/// Every local maximum of ĝ over the grid's box (interior stationary points with a negative
/// definite Hessian, maxima along a border with the gradient across it pointing out, and
/// corners with both pointing out) in the cells near the deepest node, from a lattice of
/// starts in each cell and along each border segment, polished by Newton's method: (s, ĝ).
fn local_maxima(grid: &HeightGrid, g: &[f64]) -> Vec<([f64; 2], f64)> {
    let (nu, nv) = (grid.nu, grid.nv);
    let deepest = g.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let hi = [(nu - 1) as f64, (nv - 1) as f64];
    let mut found: Vec<([f64; 2], f64)> = Vec::new();
    let mut keep = |s: [f64; 2], v: f64| {
        if !found
            .iter()
            .any(|(t, _)| (t[0] - s[0]).abs() < 1e-6 && (t[1] - s[1]).abs() < 1e-6)
        {
            found.push((s, v));
        }
    };
    // an ascent along axis `free` (the other held), or both (`free = 2`): Newton steps where
    // the Hessian is negative definite, else along the gradient, halved until ĝ rises; None
    // if it leaves the grid's box
    let ascend = |mut s: [f64; 2], free: usize| -> Option<[f64; 2]> {
        let mask = |k: usize| free == 2 || free == k;
        for _ in 0..200 {
            let (v, d, h) = interpolated(grid, g, s);
            let d = [0, 1].map(|k| if mask(k) { d[k] } else { 0.0 });
            let det = h[0] * h[2] - h[1] * h[1];
            let mut step = if free == 2 && h[0] < 0.0 && det > 0.0 {
                [
                    -(h[2] * d[0] - h[1] * d[1]) / det,
                    -(h[0] * d[1] - h[1] * d[0]) / det,
                ]
            } else if free < 2 && [h[0], h[2]][free] < 0.0 {
                let mut st = [0.0; 2];
                st[free] = -d[free] / [h[0], h[2]][free];
                st
            } else {
                // along the gradient, scaled to at most half a node
                let n = (d[0] * d[0] + d[1] * d[1]).sqrt().max(1e-300);
                [0.5 * d[0] / n, 0.5 * d[1] / n]
            };
            let len = step[0].abs().max(step[1].abs());
            if len > 0.5 {
                step = step.map(|x| x * 0.5 / len);
            }
            // converged: the step (node units) or the ascent it promises (m) at rounding
            if len < 1e-12 || (d[0] * step[0] + d[1] * step[1]).abs() < 1e-22 {
                return Some(s);
            }
            let mut t = 1.0;
            loop {
                let next = [s[0] + t * step[0], s[1] + t * step[1]];
                if (0..2).any(|k| next[k] < 0.0 || next[k] > hi[k]) {
                    return None;
                }
                if interpolated(grid, g, next).0 >= v || t < 1e-6 {
                    s = next;
                    break;
                }
                t *= 0.5;
            }
        }
        None
    };
    let starts = [0.125, 0.375, 0.625, 0.875];
    for i in 0..nu - 1 {
        for j in 0..nv - 1 {
            let near = (i.saturating_sub(2)..(i + 4).min(nu))
                .flat_map(|a| (j.saturating_sub(2)..(j + 4).min(nv)).map(move |b| (a, b)))
                .map(|(a, b)| g[grid.index(a, b)])
                .fold(f64::NEG_INFINITY, f64::max);
            if near < deepest - 100e-6 {
                continue;
            }
            let cell = [i as f64, j as f64];
            for &tu in &starts {
                for &tv in &starts {
                    if let Some(s) = ascend([cell[0] + tu, cell[1] + tv], 2) {
                        keep(s, interpolated(grid, g, s).0);
                    }
                }
            }
            // borders: the axis held at its bound must have its gradient pointing out
            let outward = |s: [f64; 2], k: usize| {
                let d = interpolated(grid, g, s).1[k];
                if s[k] == 0.0 {
                    d < 0.0
                } else {
                    d > 0.0
                }
            };
            for held in 0..2 {
                let free = 1 - held;
                for bound in [0.0, hi[held]] {
                    let at_border = if held == 0 {
                        cell[0] == bound || cell[0] + 1.0 == bound
                    } else {
                        cell[1] == bound || cell[1] + 1.0 == bound
                    };
                    if !at_border {
                        continue;
                    }
                    for &t in &starts {
                        let mut s = cell;
                        s[held] = bound;
                        s[free] += t;
                        if let Some(s) = ascend(s, free) {
                            if outward(s, held) {
                                keep(s, interpolated(grid, g, s).0);
                            }
                        }
                    }
                    // the border's corners
                    for c in [cell[free], cell[free] + 1.0] {
                        if c == 0.0 || c == hi[free] {
                            let mut s = cell;
                            s[held] = bound;
                            s[free] = c;
                            if outward(s, 0) && outward(s, 1) {
                                keep(s, interpolated(grid, g, s).0);
                            }
                        }
                    }
                }
            }
        }
    }
    found
}

/// The sampled Hertz force by brute force: K δ^e of the smooth maximum
/// δ = τ ln(1 + Σ_k (exp(δ_k/τ) − 1)) over the positive local maxima δ_k of the interpolated
/// brute-force depths within `WINDOW` of the deepest.
fn brute_hertz(sdf: &MeshSdf, grid: &HeightGrid, pose: &Pose) -> f64 {
    let g = brute_depths(sdf, grid, pose);
    let peaks: Vec<f64> = local_maxima(grid, &g)
        .into_iter()
        .map(|(_, v)| v)
        .filter(|&v| v > 0.0)
        .collect();
    let Some(m) = peaks.iter().copied().reduce(f64::max) else {
        return 0.0;
    };
    let base = (-m / TAU).exp();
    let sum: f64 = peaks
        .iter()
        .filter(|&&v| v >= m - WINDOW)
        .map(|v| ((v - m) / TAU).exp() - base)
        .sum();
    let delta = m + TAU * (base + sum).ln();
    let HertzParams { k, e, .. } = hertz_params();
    k * delta.powf(e)
}

/// The sampled Hertz contact of a 1 mm grid on the open insert surface, pressed into the
/// fan-closed condyle at 20 poses over the flexion range (20–300 µm past first touch, shifted
/// ±0.6 mm medially), each side: its force equals the brute force to 1e-9.
#[test]
fn sampled_force_on_a_fan_closed_condyle_equals_the_brute_force() {
    let p = coarse();
    for side in [Side::Medial, Side::Lateral] {
        let condyle = fan_closed_condyle(&p, side);
        let grid = insert_grid(&open_insert(&p, side));
        let sdf = MeshSdf::new(condyle.clone(), 30.0);
        let mut loaded = 0;
        for k in 0..20 {
            let theta = 5.0 + 105.0 * k as f64 / 19.0;
            let push = 0.02 + 0.28 * ((k * 7) % 5) as f64 / 4.0;
            // off the meshes' symmetry: a node exactly on the medial plane of two facets is a
            // tie the smooth distance leaves to the search (its two faces' values differ by up
            // to the smooth slack, 0.1 nm at 0.2 mm deep)
            let shift = 0.6 * (((k * 3) % 5) as f64 / 2.0 - 1.0) + 0.0137;
            let pose = insert_pose(&p, &sdf, &grid.points, theta, push, shift);
            let brute = brute_hertz(&sdf, &grid, &pose);
            let genu = genu_hertz_force(&condyle, &grid, pose);
            if brute > 1.0 {
                loaded += 1;
            }
            assert!(
                (genu - brute).abs() <= 1e-9 * brute.max(1.0),
                "{side:?} at {theta:.1}°, {push:.2} mm in: genu {genu} N, brute force {brute} N"
            );
        }
        assert!(loaded >= 18, "{side:?}: only {loaded} of 20 poses loaded");
    }
}

/// Random fan-closed condyles (4–12° profile steps, 6–16 coronal segments, 100–130°
/// posterior ends, up to 1 µm of vertex noise) at random poses: the sampled force equals the
/// brute force to 1e-9; and ±2 nm of vertex noise moves it as it moves the brute force, to
/// 1 mN.
#[test]
fn sampled_force_on_random_fan_closed_meshes_equals_the_brute_force() {
    let mut rand = lcg(2027);
    for case in 0..8 {
        let (p, side, condyle, amplitude) = random_fan_closed_condyle(&mut rand, case);
        let grid = insert_grid(&open_insert(&p, side));
        let sdf = MeshSdf::new(condyle.clone(), 30.0);
        for _ in 0..3 {
            let theta = 5.0 + 85.0 * rand();
            let push = 0.02 + 0.25 * rand();
            let shift = rand() - 0.5;
            let pose = insert_pose(&p, &sdf, &grid.points, theta, push, shift);
            let brute = brute_hertz(&sdf, &grid, &pose);
            let genu = genu_hertz_force(&condyle, &grid, pose);
            assert!(
                (genu - brute).abs() <= 1e-9 * brute.max(1.0),
                "case {case} ({:.1}° steps, {} segments, {:.2} µm noise) at {theta:.1}°: genu {genu} N, brute force {brute} N",
                p.profile_step_deg,
                p.coronal_segments,
                amplitude * 1e6
            );
            // nanometre noise on top
            let mut noisy = condyle.clone();
            for v in &mut noisy.vertices {
                *v += Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5) * 4e-9;
            }
            let noisy_sdf = MeshSdf::new(noisy.clone(), 30.0);
            let moved = genu_hertz_force(&noisy, &grid, pose) - genu;
            let moved_brute = brute_hertz(&noisy_sdf, &grid, &pose) - brute;
            assert!(
                (moved - moved_brute).abs() < 1e-3,
                "case {case} at {theta:.1}°: ±2 nm moved genu by {moved} N, the brute force by {moved_brute} N"
            );
        }
    }
}

/// The mesh contacts' model with each element's depth the condyle mesh's smooth distance (the
/// default) and the faceted one (`distance = "flat"`), against the same model on the condyle's
/// closed form (`geometry = "analytic"`, the exact surface the meshes tessellate at 3° steps):
/// the smooth distance's compartment forces within 0.3 N of the exact ones over 5–110°
/// (measured 0.10 N) and its internal rotation within 0.05° (0.02°); the flat distance rocks
/// the knee over the facets, 1.41 N and 0.12° apart (asserted within 2 N and 0.2°).
#[test]
fn the_smooth_distance_on_the_mesh_model_matches_the_condyles_closed_form() {
    use genu_core::model::Model;
    use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let text = std::fs::read_to_string(dir.join("tka_meshes.toml")).unwrap();
    let flex = |text: &str| {
        let m = Model::from_str(text, "tka_meshes.toml", &dir).unwrap();
        run(&m, &FlexionOptions::from_model(&m, Solver::QuasiStatic)).unwrap()
    };
    let edit = |from: &str, to: &str, t: &str| {
        assert!(t.contains(from), "{from}");
        t.replace(from, to)
    };
    let law = "law = \"foundation\"";
    let analytic = edit(
        "mesh = \"../meshes/femoral_condyles_fan.obj\"",
        "mesh = \"builtin:femoral_component\"",
        &edit(law, &format!("{law}\ngeometry = \"analytic\""), &text),
    );
    let flat = edit(law, &format!("{law}\ndistance = \"flat\""), &text);
    let (exact, smooth, flat) = (flex(&analytic), flex(&text), flex(&flat));
    let worst = |a: &genu_core::record::Record, col: &str| {
        let (x, y) = (a.values(col).unwrap(), exact.values(col).unwrap());
        x.iter()
            .zip(&y)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    };
    for (col, smooth_tol, flat_tol) in [
        ("medial_contact_N", 0.3, 2.0),
        ("lateral_contact_N", 0.3, 2.0),
        ("internal_rotation_deg", 0.05, 0.2),
    ] {
        let (s, f) = (worst(&smooth, col), worst(&flat, col));
        assert!(s <= smooth_tol, "{col}: smooth {s} from the closed form");
        assert!(f <= flat_tol, "{col}: flat {f} from the closed form");
    }
}

/// The candidate lists a flexion carries from pose to pose (rebuilt by flood fill over the
/// elements' edges, their bounds carried by the motion) answer as a search from nothing does:
/// at every angle of the mesh contacts' model, on both distances, each compartment's force
/// equals an evaluation of the solution with an empty workspace to 1e-9.
#[test]
fn carried_lists_answer_as_a_fresh_search_along_a_flexion() {
    use genu_core::model::Model;
    use genu_core::scenario::passive_flexion::{run_with, FlexionOptions, Observer, Solver};
    use std::cell::RefCell;
    struct Keep(RefCell<Vec<Vec<BodyState>>>);
    impl Observer for Keep {
        fn solved(&self, _: f64, states: &[BodyState]) {
            self.0.borrow_mut().push(states.to_vec());
        }
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let text = std::fs::read_to_string(dir.join("tka_meshes.toml")).unwrap();
    let flat = text.replace(
        "law = \"foundation\"",
        "law = \"foundation\"\ndistance = \"flat\"",
    );
    for text in [text.clone(), flat] {
        let m = Model::from_str(&text, "tka_meshes.toml", &dir).unwrap();
        let keep = Keep(RefCell::new(Vec::new()));
        let opts = FlexionOptions::from_model(&m, Solver::QuasiStatic);
        let record = run_with(&m, &opts, None, &keep).into_record().unwrap();
        let states = keep.0.into_inner();
        assert_eq!(states.len(), record.rows.len());
        let sys = &m.system;
        for name in ["medial", "lateral"] {
            let carried = record.values(&format!("{name}_contact_N")).unwrap();
            let i = sys.force_index(name).unwrap();
            for (s, f) in states.iter().zip(&carried) {
                let mut loads = Loads::new(sys.ndof, false);
                let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
                sys.evaluate(
                    &mut Workspace::new(sys),
                    s,
                    EvalOptions::QUASI_STATIC,
                    &mut loads,
                    &mut out,
                );
                let fresh = out[sys.output_offsets[i]];
                assert!(
                    (fresh - f).abs() <= 1e-9 * f.max(1.0),
                    "{name}: carried {f} N, fresh {fresh} N"
                );
            }
        }
    }
}
