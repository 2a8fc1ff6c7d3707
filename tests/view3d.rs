//! The 3D view's scene, without a GPU: the tibial group is posed from each result row so that
//! the drawn tibia has exactly the row's Grood–Suntay kinematics, and bundles are coloured by
//! their tension.

use genu::render::{tension_colour, Scene};
use genu::source::{BUILTIN_MODEL, BUILTIN_NAME};
use genu_core::analysis::jcs::grood_suntay;
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::Pose;
use genu_core::model::{Model, Variation};
use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
use nalgebra::Vector3;
use std::path::Path;

#[test]
fn the_drawn_tibia_follows_the_rows_kinematics() {
    for v in [
        Variation::default(),
        Variation {
            varus_deg: 4.0,
            ..Default::default()
        },
    ] {
        let model = Model::from_str_with(BUILTIN_MODEL, BUILTIN_NAME, Path::new("."), &v).unwrap();
        let rec = run(
            &model,
            &FlexionOptions::from_model(&model, Solver::QuasiStatic),
        )
        .unwrap();
        let scene = Scene::new(&model);
        let (tb, tp) = model.tibia_frame;
        let frame0 = model.assembly[tb].world_from_body.compose(&tp);
        let femur = model.assembly[model.femur_frame.0]
            .world_from_body
            .compose(&model.femur_frame.1);
        let col = |c: &str| rec.index(c).unwrap();
        for row in [0, 40, 85, 105] {
            let (m, ribbons) = scene.frame(Some(&rec), row, &Vector3::z(), None, false);
            assert!(!ribbons.is_empty());
            let r = Mat3::from_fn(|i, j| m[(i, j)] as f64);
            let t = Vec3::new(m[(0, 3)] as f64, m[(1, 3)] as f64, m[(2, 3)] as f64) * 1e-3;
            let drawn = Pose {
                r: r * frame0.r,
                p: r * frame0.p + t,
            };
            let j = grood_suntay(&femur, &drawn, true);
            let want = |c: &str| rec.rows[row][col(c)].unwrap();
            // f32 matrices: 1e-4° and 1e-3 mm
            assert!(
                (j.flexion_deg - want("flexion_deg")).abs() < 1e-3,
                "{v:?} row {row}: flexion {} vs {}",
                j.flexion_deg,
                want("flexion_deg")
            );
            assert!((j.varus_deg - want("tibia_varus_deg")).abs() < 1e-3);
            assert!((j.internal_rotation_deg - want("internal_rotation_deg")).abs() < 1e-3);
            for (a, b) in [
                (j.anterior_mm, "anterior_mm"),
                (j.medial_mm, "medial_mm"),
                (j.proximal_mm, "proximal_mm"),
            ] {
                assert!(
                    (a - want(b)).abs() < 5e-3,
                    "{v:?} row {row}: {b} {a} vs {}",
                    want(b)
                );
            }
        }
        // without a result the tibia stays at its assembly
        let (m, _) = scene.frame(None, 0, &Vector3::z(), None, false);
        assert!((m - nalgebra::Matrix4::identity()).abs().max() < 1e-6);
    }
}

#[test]
fn bundles_go_from_grey_when_slack_to_red_at_the_calibration_limit() {
    let slack = tension_colour(0.0);
    assert_eq!(slack[0], slack[1]);
    let taut = tension_colour(50.0);
    assert!(taut[0] > 0.8 && taut[1] < 0.1 && taut[2] < 0.1);
    assert_eq!(tension_colour(80.0), taut);
    let half = tension_colour(25.0);
    assert!(half[0] > slack[0] && half[0] < taut[0] && half[1] < slack[1]);
}

/// Volume enclosed by a closed, outward-wound triangle mesh (divergence theorem).
fn volume(v: &[Vec3], f: &[[u32; 3]]) -> f64 {
    f.iter()
        .map(|t| v[t[0] as usize].dot(&v[t[1] as usize].cross(&v[t[2] as usize])) / 6.0)
        .sum()
}

fn area(v: &[Vec3], f: &[[u32; 3]]) -> f64 {
    f.iter()
        .map(|t| {
            (v[t[1] as usize] - v[t[0] as usize])
                .cross(&(v[t[2] as usize] - v[t[0] as usize]))
                .norm()
                / 2.0
        })
        .sum()
}

#[test]
fn the_coarse_level_of_detail_keeps_the_shape_with_a_fraction_of_the_triangles() {
    use genu::render::{cluster, COARSE_CELL_MM};
    let mesh = genu_core::geometry::implant::ImplantParams::default().femoral_component();
    let cell = COARSE_CELL_MM * 1e-3;
    let (v, f) = cluster(&mesh.vertices, &mesh.faces, cell);
    // the femoral component: 25 592 triangles; drawn coarse with under a quarter of them
    assert!(
        f.len() * 4 < mesh.faces.len(),
        "{} of {} triangles",
        f.len(),
        mesh.faces.len()
    );
    assert!(f.len() > 500, "{} triangles left", f.len());
    // every merged vertex is the mean of original vertices in one cell: within a cell
    // diagonal of one of them
    for p in &v {
        let near = mesh
            .vertices
            .iter()
            .map(|q| (p - q).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            near <= cell * 3f64.sqrt(),
            "a merged vertex {near:e} m from the mesh"
        );
    }
    // the same enclosed volume (the winding is kept: outward) and area within a few percent
    let (v0, a0) = (
        volume(&mesh.vertices, &mesh.faces),
        area(&mesh.vertices, &mesh.faces),
    );
    let (v1, a1) = (volume(&v, &f), area(&v, &f));
    assert!(
        v0 > 0.0 && ((v1 - v0) / v0).abs() < 0.05,
        "volume {v1:e} vs {v0:e} m³"
    );
    assert!(((a1 - a0) / a0).abs() < 0.05, "area {a1:e} vs {a0:e} m²");
    // deterministic
    assert_eq!(cluster(&mesh.vertices, &mesh.faces, cell), (v, f));
}
