//! The gaps and the stress test against hand computations, on a knee whose answer is known:
//! a fixed box for the femur, two 1 mm² plates on the tibia (elastic foundation, a layer thin
//! enough to be a pivot) at z = ±35 mm, and one vertical bundle between them, 60 mm long at
//! assembly and 6 % strained (its linear region) — split into two halves 5 mm in front of and
//! behind the midline (k/2 each: the same stretch, and a torsional stiffness about the tibial
//! axis once the plates lift), attached 20 mm above the tibia's centre (so that it hangs, the
//! paddles' pushes below the attachment).
//!
//! * Gaps: under F a compartment the plates leave the box once 2F exceeds the bundle's
//!   tension; then T = 2F, the strain is 2F/k + ε_L and the gap is
//!   g = l0 (1 + 2F/k + ε_L) − l_R, with l0 = l_R/(1 + ε_R).
//! * Stress test: a varus moment M beyond the lateral plate's lift-off turns the tibia about
//!   the medial plate; the bundle, d = 35 mm from it, carries M = T d, so the opening grows
//!   by dθ/dM = (1 + k/(l0 k_c)) / (k d²/l0 − T h): its axial stiffness k/l0 at the arm d, less
//!   the tension's pull at the attachment h = 10 mm below the plate (the plate slides freely),
//!   the plate's thin layer k_c in series.

use genu_core::model::Model;
use genu_core::scenario::{gaps, stress};
use std::path::{Path, PathBuf};

const K: f64 = 20_000.0; // N per unit strain
const EPS_R: f64 = 0.06;
const EPS_L: f64 = 0.03;
const L_R: f64 = 0.060; // m
const D: f64 = 0.035; // m, the bundle to each plate

/// A closed axis-aligned box's OBJ (mm), faces outward.
fn box_obj(lo: [f64; 3], hi: [f64; 3]) -> String {
    let mut s = String::new();
    for k in 0..8 {
        let p = [
            if k & 1 == 0 { lo[0] } else { hi[0] },
            if k & 2 == 0 { lo[1] } else { hi[1] },
            if k & 4 == 0 { lo[2] } else { hi[2] },
        ];
        s.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    // vertex k = x + 2y + 4z (1-based below); each face's quads wound outward
    for f in [
        [1, 3, 4, 2], // z = lo
        [5, 6, 8, 7], // z = hi
        [1, 5, 7, 3], // x = lo
        [2, 4, 8, 6], // x = hi
        [1, 2, 6, 5], // y = lo
        [3, 7, 8, 4], // y = hi
    ] {
        s.push_str(&format!(
            "f {} {} {}\nf {} {} {}\n",
            f[0], f[1], f[2], f[0], f[2], f[3]
        ));
    }
    s
}

/// Writes the box knee into a fresh folder; returns the model's path.
fn write(tag: &str) -> (PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("genu-box-knee-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("femur.obj"),
        box_obj([-30.0, 0.0, -40.0], [30.0, 40.0, 40.0]),
    )
    .unwrap();
    for (name, z) in [
        ("plate_medial.obj", D * 1e3),
        ("plate_lateral.obj", -D * 1e3),
    ] {
        std::fs::write(
            dir.join(name),
            box_obj([-0.5, -1.0, z - 0.5], [0.5, 0.0, z + 0.5]),
        )
        .unwrap();
    }
    let contact = |side: &str| {
        format!(
            "[[contact]]\nname = \"{side}\"\nlaw = \"foundation\"\nmodulus_mpa = 648\npoisson = 0.46\nlayer_thickness_mm = 0.1\nsampled = \"plate_{side}\"\nsample_direction = [0.0, 1.0, 0.0]\ntarget = \"femur\"\n\n"
        )
    };
    let text = format!(
        r#"[model]
name = "box_knee"
side = "left"
femur_frame = "femur"
tibia_frame = "tibia"

[world]
gravity_m_s2 = [0.0, 0.0, 0.0]

[[body]]
name = "femur"
motion = "fixed"
mesh = "femur.obj"
density_kg_m3 = 1000

[[body]]
name = "tibia"
ellipsoid_mm = [20.0, 20.0, 20.0]
mass_kg = 1.0
position_mm = [0.0, -30.0, 0.0]

[[body]]
name = "plate_medial"
mesh = "plate_medial.obj"
density_kg_m3 = 1000

[[body]]
name = "plate_lateral"
mesh = "plate_lateral.obj"
density_kg_m3 = 1000

[[body]]
name = "dummy"
ellipsoid_mm = [5.0, 5.0, 5.0]
density_kg_m3 = 1000
position_mm = [0.0, -300.0, 0.0]

[[joint]]
name = "medial_plate_on_tibia"
type = "fixed"
parent = "tibia"
child = "plate_medial"

[[joint]]
name = "lateral_plate_on_tibia"
type = "fixed"
parent = "tibia"
child = "plate_lateral"

[[joint]]
name = "flexion_drive"
type = "revolute"
parent = "ground"
child = "dummy"
origin_mm = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, -1.0]
drive = {{ profile = "quintic", from_deg = 0.0, to_deg = 2.0, start_s = 0.0, end_s = 1.0 }}

[[ligament]]
name = "bundle_anterior"
stiffness_n_per_strain = {half}
origin = {{ body = "femur", point_mm = [5.0, 50.0, 0.0] }}
insertion = {{ body = "tibia", point_mm = [5.0, 20.0, 0.0] }}
reference_strain = {EPS_R}

[[ligament]]
name = "bundle_posterior"
stiffness_n_per_strain = {half}
origin = {{ body = "femur", point_mm = [-5.0, 50.0, 0.0] }}
insertion = {{ body = "tibia", point_mm = [-5.0, 20.0, 0.0] }}
reference_strain = {EPS_R}

{medial}{lateral}[scenario]
kind = "passive_flexion"
drive_joint = "flexion_drive"
start_deg = 0.0
end_deg = 2.0
step_deg = 1.0
"#,
        half = K / 2.0,
        medial = contact("medial"),
        lateral = contact("lateral"),
    );
    let path = dir.join("box_knee.toml");
    std::fs::write(&path, text).unwrap();
    (dir, path)
}

fn build(path: &Path) -> genu_core::Result<Model> {
    Model::load(path)
}

/// The gap under F a compartment is l0 (1 + 2F/k + ε_L) − l_R, to 1 %, in both compartments
/// alike; under a force the bundle's tension holds, no gap.
#[test]
fn the_gap_is_the_bundles_stretch_under_the_distraction() {
    let (dir, path) = write("gaps");
    let l0 = L_R / (1.0 + EPS_R);
    for f in [400.0, 500.0] {
        let g = gaps::run(&|| build(&path), f).unwrap();
        let expect_mm = (l0 * (1.0 + 2.0 * f / K + EPS_L) - L_R) * 1e3;
        for r in &g.rows {
            for (side, gap) in [("medial", r.medial_gap_mm), ("lateral", r.lateral_gap_mm)] {
                assert!(
                    (gap - expect_mm).abs() < 0.01 * expect_mm,
                    "{f} N, {side} at {}°: {gap:.4} mm, expected {expect_mm:.4} mm",
                    r.driver_deg
                );
            }
        }
    }
    // the bundle's 600 N holds 2 × 250 N: the plates stay on the box
    let g = gaps::run(&|| build(&path), 250.0).unwrap();
    assert!(g
        .rows
        .iter()
        .all(|r| r.medial_gap_mm == 0.0 && r.lateral_gap_mm == 0.0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Beyond the lateral plate's lift-off the opening grows with the moment as the bundle's
/// stiffness at its arm says, to 2 % (measured 1.2 %); the lateral plate opens, the medial one
/// stays loaded; valgus is the mirror image.
#[test]
fn the_opening_grows_as_the_bundles_stiffness_at_its_arm() {
    let (dir, path) = write("stress");
    let run = |m: f64| {
        stress::run(
            &|| build(&path),
            &stress::StressOptions {
                flexions_deg: vec![0.0],
                moment_nm: m,
            },
        )
        .unwrap()
    };
    // beyond the lift-off moment T0 d (≈ 596 N × 35 mm = 20.9 N·m)
    let (ma, mb) = (21.5, 22.5);
    let (a, b) = (run(ma), run(mb));
    let l0 = L_R / (1.0 + EPS_R);
    // the incremental stiffness about the medial plate: the bundle's k d²/l0, less its tension
    // T = M/d times its attachment's depth below the plate (h = 10 mm: an upward pull below the
    // pivot, the plate free to slide), the plate's layer in series (k_c = K_el × 1 mm²)
    let t = 0.5 * (ma + mb) / D;
    let k_c = 648e6 * (1.0 - 0.46) / ((1.0 + 0.46) * (1.0 - 2.0 * 0.46) * 0.1e-3) * 1e-6;
    let stiffness = K * D * D / l0 - t * 0.010;
    let expect = ((mb - ma) / stiffness * (1.0 + K / (l0 * k_c))).to_degrees();
    let varus = |rows: &[stress::StressRow]| *rows.iter().find(|r| r.moment_nm > 0.0).unwrap();
    let (va, vb) = (varus(&a), varus(&b));
    let got = vb.opening_deg - va.opening_deg;
    assert!(
        (got - expect).abs() < 0.02 * expect,
        "{got:.5}° per N·m, expected {expect:.5}°"
    );
    assert!(
        va.lateral_opening_mm > 0.05 && va.medial_opening_mm == 0.0,
        "{va:?}"
    );
    let valgus = |rows: &[stress::StressRow]| *rows.iter().find(|r| r.moment_nm < 0.0).unwrap();
    let (ga, gb) = (valgus(&a), valgus(&b));
    assert!(((gb.opening_deg - ga.opening_deg) + got).abs() < 0.01 * expect);
    assert!(
        ga.medial_opening_mm > 0.05 && ga.lateral_opening_mm == 0.0,
        "{ga:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A compartment contact that does not measure its clearance (a sphere's) is refused by the
/// gaps and the stress test, naming it, rather than read as a closed compartment.
#[test]
fn a_contact_without_a_clearance_is_refused() {
    let (dir, path) = write("sphere");
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text.find("[[contact]]\nname = \"medial\"").unwrap();
    let end = start + text[start..].find("\n\n").unwrap();
    let sphere = "[[contact]]\nname = \"medial\"\nlaw = \"hertz\"\ngeometry = \"sphere\"\nsampled = \"tibia\"\ntarget = \"femur\"\nsphere = { centre_mm = [0.0, 25.0, 35.0], radius_mm = 5.0 }\nstiffness_n_per_mm_e = 30000.0\nexponent = 1.5";
    let changed = format!("{}{sphere}{}", &text[..start], &text[end..]);
    let p2 = dir.join("sphere_knee.toml");
    std::fs::write(&p2, changed).unwrap();
    let e = gaps::run(&|| build(&p2), 100.0).unwrap_err().to_string();
    assert!(
        e.contains("contact 'medial' of model 'box_knee' does not measure its clearance"),
        "{e}"
    );
    let opts = stress::StressOptions {
        flexions_deg: vec![0.0],
        ..Default::default()
    };
    let e = stress::run(&|| build(&p2), &opts).unwrap_err().to_string();
    assert!(e.contains("does not measure its clearance"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
