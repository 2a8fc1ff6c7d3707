//! The elastic foundation against the parametric femoral component's closed-form condyle
//! (`geometry = "analytic"` on a foundation contact; the squat's tibiofemoral contact): the
//! element stiffness of thesis Table 9 through a model file, the candidate search on the
//! analytic target against a brute force along a path of poses, and the built-in knee's
//! flexion on it against the faceted mesh's.

mod common;
use common::free;
use genu_core::force::contact_ef::{foundation_modulus, FoundationContact};
use genu_core::force::ContactPair;
use genu_core::geometry::implant::{ImplantParams, Side};
use genu_core::geometry::implant_surface::CondyleSurface;
use genu_core::geometry::target::Target;
use genu_core::math::{exp_so3, Mat3, Vec3};
use genu_core::mech::{
    Body, BodyId, BodyState, EvalOptions, Loads, Motion, Pose, System, Workspace,
};
use genu_core::model::{Model, Variation};
use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
use std::path::Path;

/// One 4 mm² element (an equilateral triangle facing +y) pressed 0.02 mm into the medial
/// condyle's distal point through a model file: 1198 N/mm × 0.02 mm (thesis Table 9: E 648
/// MPa, ν 0.46, h 10 mm), to 1e-9 — on the medium component and on it scaled ×1.21
/// (`mesh_scale`, the squat's size: the closed form scales with the mesh).
#[test]
fn a_4_mm2_element_is_1198_n_per_mm_through_the_model() {
    for scale in [1.0, 1.21] {
        element_stiffness_at(scale);
    }
}

fn element_stiffness_at(scale: f64) {
    let dir = std::env::temp_dir().join(format!("genu_ef_kel_{}_{scale}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a = (16.0 / 3f64.sqrt()).sqrt(); // side of an equilateral triangle of 4 mm²
    let (h, r) = (a * 3f64.sqrt() / 2.0, a / 3f64.sqrt());
    // a closed prism 1 mm deep whose top (y = 0) is the element: only faces towards the
    // condyle are elements
    let tri = [(-a / 2.0, h - r), (a / 2.0, h - r), (0.0, -r)];
    let mut obj = String::new();
    for y in [0.0, -1.0] {
        for (x, z) in tri {
            obj += &format!("v {x:.15} {y} {z:.15}\n");
        }
    }
    obj += "f 1 2 3\nf 4 6 5\nf 1 5 2\nf 1 4 5\nf 2 6 3\nf 2 5 6\nf 3 4 1\nf 3 6 4\n";
    std::fs::write(dir.join("pad.obj"), obj).unwrap();
    let ip = ImplantParams::default().scaled(scale);
    let ((px, py), _) = ip.profile(0.0);
    let delta = 0.02;
    let zc = ip.condyle_spacing / 2.0;
    let text = format!(
        r#"[model]
name = "kel"
side = "left"
femur_frame = "femur"
tibia_frame = "pad"

[[body]]
name = "femur"
motion = "fixed"
mesh = "builtin:femoral_component"
mesh_scale = [{scale}, {scale}, {scale}]
density_kg_m3 = 4850

[[body]]
name = "pad"
mesh = "pad.obj"
mass_kg = 0.01
position_mm = [{px:.15}, {:.15}, {zc:.15}]

[[contact]]
name = "ef"
law = "foundation"
geometry = "analytic"
sampled = "pad"
target = "femur"
sample_direction = [0.0, 1.0, 0.0]
modulus_mpa = 648
poisson = 0.46
layer_thickness_mm = 10
"#,
        py + delta
    );
    let model = Model::from_str_with(&text, "kel.toml", &dir, &Variation::default()).unwrap();
    let sys = &model.system;
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    sys.evaluate(
        &mut Workspace::new(sys),
        &model.assembly,
        EvalOptions::QUASI_STATIC,
        &mut loads,
        &mut out,
    );
    let kel = foundation_modulus(648e6, 0.46, 0.010) * 4e-6; // N/m
    assert!((kel / 1e3 - 1198.0).abs() < 0.5, "K_el {} N/mm", kel / 1e3);
    let expect = kel * delta * 1e-3;
    assert!(
        (out[0] - expect).abs() < 1e-9 * expect,
        "{} N against {expect} N",
        out[0]
    );
    assert_eq!(out[6], 1.0, "one element in contact");
    // the scaled closed form is the scaled mesh's surface: its articular vertices lie on it
    // to the facets' chord error (≈ 10 µm × the scale)
    if scale != 1.0 {
        let mesh = genu_core::model::builtin_mesh("femoral_component").unwrap();
        let c = CondyleSurface::new(&ip, Side::Medial);
        // the outer articular surface's vertices (the shell's inner ones lie 8 mm × the
        // scale inside)
        let d: Vec<f64> = mesh
            .vertices
            .iter()
            .map(|v| v * scale)
            .filter(|v| v.z > 0.0 && v.y < 0.0 && (v.z - zc * 1e-3).abs() < 8e-3)
            .map(|v| c.distance(&v).sd.abs())
            .filter(|d| *d < 2e-3)
            .collect();
        let on = d.iter().fold(0.0f64, |a, b| a.max(*b));
        assert!(d.len() > 1000, "{} vertices", d.len());
        assert!(
            on < 20e-6,
            "a scaled vertex {} µm off the scaled surface",
            on * 1e6
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Σ over every element of K_i max(0, depth_i), the depth the condyle's closed-form distance
/// at the element's centre (the brute force).
fn brute_force(c: &CondyleSurface, centres: &[Vec3], areas: &[f64], k: f64, rel: &Pose) -> f64 {
    centres
        .iter()
        .zip(areas)
        .map(|(x, a)| k * a * (-c.distance(&rel.apply(x)).sd).max(0.0))
        .sum()
}

/// A 0.7 mm grid of elements under the medial condyle, moved along a path of poses (sliding,
/// rolling, pressing and lifting off): the contact's force equals the brute force at every
/// pose to 1e-9 relative (the candidate lists carried from pose to pose miss no element).
#[test]
fn the_search_on_the_closed_form_misses_no_element() {
    let surface = CondyleSurface::new(&ImplantParams::default(), Side::Medial);
    let ((px, py), _) = ImplantParams::default().profile(0.0);
    let (px, py) = (px * 1e-3, py * 1e-3);
    let mut centres = Vec::new();
    for i in -30..=30 {
        for k in -20..=20 {
            // a dish of 60 mm radius, the element centres on it
            let (x, z) = (i as f64 * 0.7e-3, k as f64 * 0.7e-3);
            let y =
                0.06 - (0.06f64.powi(2) - x * x).sqrt() + 0.024 - (0.024f64.powi(2) - z * z).sqrt();
            centres.push(Vec3::new(x, y, z));
        }
    }
    let areas = vec![0.49e-6; centres.len()];
    let k = foundation_modulus(648e6, 0.46, 0.010);
    let contact = FoundationContact::new(
        ContactPair {
            name: "ef".into(),
            body_a: BodyId(1),
            body_b: BodyId(0),
        },
        centres.clone(),
        areas.clone(),
        k,
        Target::Condyle {
            surface: surface.clone(),
            frame: Pose::identity(),
        },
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
        vec![Box::new(contact)],
        vec![],
    );
    let mut ws = Workspace::new(&sys);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    let mut touched = 0;
    for step in 0..400 {
        let t = step as f64 / 400.0;
        // press in and lift off twice, slide ±4 mm, roll ±10°, tilt ±2°
        let pose = Pose {
            r: exp_so3(&Vec3::new(
                0.035 * (9.0 * t).sin(),
                0.05 * (5.0 * t).cos(),
                0.17 * (6.0 * t).sin(),
            )),
            p: Vec3::new(
                px + 4e-3 * (7.0 * t).sin(),
                py - 0.3e-3 + 0.5e-3 * (4.0 * std::f64::consts::PI * t).cos(),
                0.022 + 1e-3 * (3.0 * t).sin(),
            ),
        };
        let states = vec![
            BodyState::at_rest(Pose::identity()),
            BodyState::at_rest(pose),
        ];
        let mut loads = Loads::new(sys.ndof, step % 3 == 0);
        sys.evaluate(
            &mut ws,
            &states,
            EvalOptions::QUASI_STATIC,
            &mut loads,
            &mut out,
        );
        let expect = brute_force(&surface, &centres, &areas, k, &pose);
        if expect > 0.0 {
            touched += 1;
        }
        assert!(
            (out[0] - expect).abs() <= 1e-9 * expect.max(1e-3),
            "pose {step}: {} N against the brute force's {expect} N",
            out[0]
        );
    }
    assert!(touched > 100 && touched < 390, "{touched} poses in contact");
}

/// The built-in knee on the foundation against the condyles' closed form and against their
/// faceted mesh (1.5° profile steps, 24 coronal segments): every compartment force within
/// 1.5 N and 2 % at every angle, the kinematics within 0.1° and 0.05 mm.
#[test]
fn the_closed_form_and_the_mesh_give_the_same_flexion() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml");
    let text =
        genu_core::model::variants::on_foundation(&std::fs::read_to_string(path).unwrap()).unwrap();
    let analytic = text.replace(
        "law = \"foundation\"",
        "law = \"foundation\"\ngeometry = \"analytic\"",
    );
    let flex = |t: &str| {
        let m = Model::from_str_with(t, "ef.toml", Path::new("."), &Variation::default()).unwrap();
        run(&m, &FlexionOptions::from_model(&m, Solver::QuasiStatic)).unwrap()
    };
    let (a, m) = (flex(&analytic), flex(&text));
    for col in ["medial_contact_N", "lateral_contact_N"] {
        let (va, vm) = (a.values(col).unwrap(), m.values(col).unwrap());
        for (k, (x, y)) in va.iter().zip(&vm).enumerate() {
            assert!(
                (x - y).abs() < 1.5f64.max(0.02 * y.abs()),
                "{col} row {k}: {x} N analytic, {y} N mesh"
            );
        }
    }
    for (col, tol) in [("internal_rotation_deg", 0.1), ("anterior_mm", 0.05)] {
        let (va, vm) = (a.values(col).unwrap(), m.values(col).unwrap());
        let worst = va
            .iter()
            .zip(&vm)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < tol, "{col}: {worst}");
    }
}
