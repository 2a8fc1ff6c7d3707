//! The analytic Hertz contact of the parametric implant (`geometry = "analytic"`,
//! force/contact_analytic.rs): its Jacobian against central differences of its generalised
//! forces, its agreement with the sampled contact over the passive flexion, and the errors of
//! a model that asks for it without the built-in implant.

mod common;
use genu_core::mech::Workspace;
use genu_core::model::{Model, Variation};
use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
use std::path::Path;

const MODEL: &str = include_str!("../../../assets/models/tka_balancing.toml");

/// The shipped model with each contact's geometry set to `geometry`.
fn with_geometry(geometry: &str) -> String {
    common::with_geometry(MODEL, geometry)
}

fn model(geometry: &str, v: &Variation) -> Model {
    Model::from_str_with(
        &with_geometry(geometry),
        "tka_balancing.toml",
        Path::new("assets/models"),
        v,
    )
    .unwrap()
}

/// K = ∂Q/∂Δ of the whole system (both contacts in it) against central differences at the
/// assembled knee pressed 40 µm into both dishes and turned to 40° and 90°: every column within
/// 1e-5 of the largest entry (the contacts' stiffness dominates it).
#[test]
fn the_jacobian_is_the_derivative_of_the_forces() {
    let mut ws = Workspace::default();
    let m = model("analytic", &Variation::default());
    let sys = &m.system;
    let tibia = m.tibia_frame.0;
    for theta in [0.0f64, 35.0, 85.0] {
        let rot = genu_core::math::exp_so3(
            &(genu_core::math::Vec3::new(0.0, 0.0, -1.0) * theta.to_radians()),
        );
        let mut st = m.assembly.clone();
        let up = rot * m.assembly[tibia].world_from_body.r * genu_core::math::Vec3::y() * 40e-6;
        for (b, s) in st.iter_mut().enumerate() {
            if sys.bodies[b].dof.is_some() {
                s.world_from_body.r = rot * s.world_from_body.r;
                s.world_from_body.p = rot * s.world_from_body.p + up;
            }
        }
        let (k, _, columns) = common::stiffness_and_differences(sys, &mut ws, &st, |_| 1e-8);
        let scale = k.abs().max();
        for (j, num) in columns.iter().enumerate() {
            let err = (num - k.column(j)).abs().max();
            assert!(
                err < 1e-5 * scale,
                "θ {theta}°, column {j}: error {err:e} of {scale:e}\nnum {num}\nana {}",
                k.column(j)
            );
        }
    }
}

/// The passive flexion with the analytic contact and with the sampled one agree within the
/// sampled contact's own discretisation error: docs/validation.md has it within 0.14 N of a
/// 0.5 mm grid where the depth field is smooth; at the condyle's profile's curvature jump (its
/// distal arc handing over to the posterior one at 15°) the spline through the 1 mm nodes errs
/// most, and the largest difference is there, 0.30 N of medial contact at 16° (balanced).
/// Measured: balanced ≤ 0.30 N, 4° varus ≤ 0.12 N, 4° anterior slope with a 2 mm thicker
/// insert (contacts of a few hundred newtons) ≤ 0.43 N; every force within 0.3 N + 0.2 % of
/// itself.
#[test]
fn the_flexion_agrees_with_the_sampled_contact() {
    for v in [
        Variation::default(),
        Variation {
            varus_deg: 4.0,
            ..Default::default()
        },
        Variation {
            slope_deg: -4.0,
            thickness_mm: 2.0,
            ..Default::default()
        },
    ] {
        let (a, s) = (model("analytic", &v), model("sampled", &v));
        let ra = run(&a, &FlexionOptions::from_model(&a, Solver::QuasiStatic)).unwrap();
        let rs = run(&s, &FlexionOptions::from_model(&s, Solver::QuasiStatic)).unwrap();
        for c in ra
            .columns
            .iter()
            .filter(|c| c.ends_with("_N") && !c.starts_with("residual"))
        {
            let (x, y) = (ra.values(c).unwrap(), rs.values(c).unwrap());
            // the excess over 0.3 N + 0.2 % of the force
            let worst = x
                .iter()
                .zip(&y)
                .map(|(p, q)| (p - q).abs() - (0.3 + 2e-3 * q.abs()))
                .fold(f64::NEG_INFINITY, f64::max);
            assert!(
                worst < 0.0,
                "{v:?}: {c} differs by {worst:.3} N more than 0.3 N + 0.2 %"
            );
        }
    }
}

#[test]
fn a_model_without_the_built_in_implant_is_told_what_analytic_needs() {
    let text = with_geometry("analytic").replacen(
        "mesh = \"builtin:insert_medial\"",
        "ellipsoid_mm = [20.0, 5.0, 15.0]",
        1,
    );
    let e = Model::from_str(&text, "m.toml", Path::new("."))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("geometry") && e.contains("built-in insert half"),
        "{e}"
    );
    let text = with_geometry("exact");
    let e = Model::from_str(&text, "m.toml", Path::new("."))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains("expected 'sampled' or 'analytic', found 'exact'"),
        "{e}"
    );
}
