//! The assembled TKA model's stiffness K = ∂Q/∂x (every element's Jacobian summed by the
//! system) against central differences of the generalised forces Q, at poses pushed into both
//! insert halves, on the shipped (analytic) and the sampled contact geometry. Newton's
//! convergence rests on K: an element whose Jacobian drifts from its forces shows here even
//! where its own test (tests/jacobians.rs) passes on a simpler pair.
//!
//! At rest the velocity terms the Jacobians neglect vanish, so K must match the differences
//! to their truncation and rounding (steps of 1 nm and 10 nrad): a column's error, relative to
//! its largest entry (or 1 N/m), stays below 1e-3. Measured: 4.4e-6 sampled, 1.8e-4 analytic
//! (its maximiser's motion is a second-order model of the ascent's); a missing term is of
//! order 1.

mod common;
use genu_core::mech::{System, Workspace};
use genu_core::model::{Model, Variation};
use nalgebra::DVector;
use std::path::Path;

/// The worst column error of K at `trials` poses near the assembly, pushed 60 µm into the
/// inserts, and the smallest compartment force seen (N).
fn worst_column_error(model: &Model, trials: usize) -> (f64, f64) {
    let sys: &System = &model.system;
    let n = sys.ndof;
    let contact = |out: &[f64], name: &str| out[sys.output_offsets[sys.force_index(name).unwrap()]];
    let (mut worst, mut least_force) = (0.0f64, f64::INFINITY);
    for trial in 0..trials {
        let mut dx = DVector::zeros(n);
        for i in 0..n {
            dx[i] = ((trial * 7 + i * 13) as f64).sin() * 2e-5;
        }
        dx[1] += 6e-5; // proximally, into both compartments
        let states = sys.moved(&model.assembly, &dx);
        let mut ws = Workspace::new(sys);
        let h = |j: usize| if j < 3 { 1e-9 } else { 1e-8 };
        let (k, out, columns) = common::stiffness_and_differences(sys, &mut ws, &states, h);
        least_force = least_force.min(contact(&out, "medial").min(contact(&out, "lateral")));
        for (j, num) in columns.iter().enumerate() {
            let err = (num - k.column(j)).abs().max() / k.column(j).abs().max().max(1.0);
            worst = worst.max(err);
        }
    }
    (worst, least_force)
}

fn shipped_text() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml");
    std::fs::read_to_string(path).unwrap()
}

#[test]
fn the_shipped_models_stiffness_is_its_forces_derivative() {
    let model = Model::from_str_with(
        &shipped_text(),
        "tka_balancing.toml",
        Path::new("."),
        &Variation::default(),
    )
    .unwrap();
    let (worst, least) = worst_column_error(&model, 6);
    eprintln!("analytic: worst column error {worst:.3e}, least compartment force {least:.1} N");
    assert!(
        least > 10.0,
        "the poses should load both compartments: {least} N"
    );
    assert!(worst < 1e-3, "worst column error {worst:e}");
}

#[test]
fn the_sampled_models_stiffness_is_its_forces_derivative() {
    let text = common::with_geometry(&shipped_text(), "sampled");
    let model = Model::from_str_with(
        &text,
        "tka_balancing.toml",
        Path::new("."),
        &Variation::default(),
    )
    .unwrap();
    let (worst, least) = worst_column_error(&model, 6);
    eprintln!("sampled: worst column error {worst:.3e}, least compartment force {least:.1} N");
    assert!(
        least > 10.0,
        "the poses should load both compartments: {least} N"
    );
    assert!(worst < 1e-3, "worst column error {worst:e}");
}

/// The insert designs' closed forms (a chain of arcs and lines): the ultra-congruent insert
/// and each compartment of the medial-pivot one (its flat lateral middle, its medial dwell of
/// 0.98 sagittal conformity) beside a standard half: the same check.
#[test]
fn the_insert_designs_stiffness_is_their_forces_derivative() {
    for (medial, lateral) in [("uc", "uc"), ("mp", "standard"), ("standard", "mp")] {
        let name = |d: &str, side: &str| match d {
            "standard" => format!("builtin:insert_{side}"),
            d => format!("builtin:insert_{d}_{side}"),
        };
        let text = shipped_text()
            .replace("builtin:insert_medial", &name(medial, "medial"))
            .replace("builtin:insert_lateral", &name(lateral, "lateral"));
        let model =
            Model::from_str_with(&text, "design.toml", Path::new("."), &Variation::default())
                .unwrap();
        let (worst, least) = worst_column_error(&model, 6);
        eprintln!(
            "{medial}/{lateral}: worst column error {worst:.3e}, least compartment force {least:.1} N"
        );
        assert!(
            least > 10.0,
            "the poses should load both compartments: {least} N"
        );
        assert!(
            worst < 1e-3,
            "{medial}/{lateral}: worst column error {worst:e}"
        );
    }
}
