//! Zero-load-length tuning (Guess & Razu, physics.md) on the shipped TKA model: the start puts
//! every bundle at the reference strain in the settled pose at 5°, the tuning moves a bundle in
//! steps of 1 % of its start until every bundle is taut somewhere (≥ 1 N) and none exceeds
//! 50 N, and the shipped file is the fixed point of both.

use genu_core::model::Model;
use genu_core::scenario::calibration::{
    calibrate, max_forces, reference_strain_at_start, MAX_N, REFERENCE_STRAIN, STRAIN_TOL, TAUT_N,
};
use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
use std::path::Path;

fn shipped() -> (Model, FlexionOptions) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let model = Model::from_str(&text, "tka_balancing.toml", path.parent().unwrap()).unwrap();
    let opts = FlexionOptions::from_model(&model, Solver::QuasiStatic);
    (model, opts)
}

const BUNDLES: [&str; 6] = ["aMCL", "iMCL", "pMCL", "aLCL", "sLCL", "pLCL"];

fn l0(model: &Model, name: &str) -> f64 {
    model.system.forces[model.system.force_index(name).unwrap()]
        .zero_load_length()
        .unwrap()
}

fn set_l0(model: &mut Model, name: &str, v: f64) {
    let i = model.system.force_index(name).unwrap();
    model.system.forces[i].set_zero_load_length(v);
}

#[test]
fn the_start_puts_every_bundle_at_the_reference_strain_in_the_settled_pose() {
    let (mut model, opts) = shipped();
    // disturb every length by a different amount (±2 %), so the start has work to do
    for (k, b) in BUNDLES.iter().enumerate() {
        let v = l0(&model, b) * (1.0 + 0.02 * (k as f64 / 2.5 - 1.0));
        set_l0(&mut model, b, v);
    }
    let mut errors = Vec::new();
    let solves = reference_strain_at_start(&mut model, &opts, REFERENCE_STRAIN, |_, worst| {
        errors.push(worst)
    })
    .unwrap();
    assert_eq!(solves, errors.len());
    assert!(solves > 1 && solves < 50, "{solves} solves");
    // the fixed-point iteration contracts: each step's error is smaller than the last
    assert!(errors.windows(2).all(|w| w[1] < w[0]), "{errors:?}");
    let first = FlexionOptions {
        end_deg: opts.start_deg,
        ..opts
    };
    let rec = run(&model, &first).unwrap();
    for b in BUNDLES {
        let eps = rec.values(&format!("{b}_strain")).unwrap()[0];
        assert!(
            (eps - REFERENCE_STRAIN).abs() <= STRAIN_TOL,
            "{b}: strain {eps} at 5°"
        );
    }
    // bad reference strains are refused with the accepted range
    let e = reference_strain_at_start(&mut model, &opts, -0.01, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected a value above 0 and below 0.5"), "{e}");
}

#[test]
fn the_shipped_model_is_the_fixed_point_of_its_own_calibration() {
    let (mut model, opts) = shipped();
    let before: Vec<f64> = BUNDLES.iter().map(|b| l0(&model, b)).collect();
    reference_strain_at_start(&mut model, &opts, REFERENCE_STRAIN, |_, _| {}).unwrap();
    let cal = calibrate(&mut model, &opts, 80, |_, _| {}).unwrap();
    assert_eq!(
        cal.iterations, 1,
        "the shipped model already meets the criterion"
    );
    for (b, was) in BUNDLES.iter().zip(before) {
        // 0.1 µm: the file's 6 decimals in mm, plus the start's strain tolerance (1e-7 of ≈ 90 mm)
        assert!(
            (l0(&model, b) - was).abs() < 1e-7,
            "{b}: {} mm, shipped {} mm",
            l0(&model, b) * 1e3,
            was * 1e3
        );
    }
}

#[test]
fn a_too_tight_bundle_lengthens_and_a_slack_one_shortens_in_one_percent_steps() {
    let (mut model, opts) = shipped();
    // aMCL 8 % shorter (far above 50 N in flexion), pLCL 8 % longer (never taut)
    let tight = l0(&model, "aMCL") * 0.92;
    let slack = l0(&model, "pLCL") * 1.08;
    set_l0(&mut model, "aMCL", tight);
    set_l0(&mut model, "pLCL", slack);
    let before = max_forces(&model, &run(&model, &opts).unwrap());
    assert!(before[0].1 > MAX_N && before[5].1 < TAUT_N, "{before:?}");
    let mut runs = 0;
    let cal = calibrate(&mut model, &opts, 80, |it, _| runs = it).unwrap();
    assert_eq!(cal.iterations, runs);
    assert!(cal.iterations > 2, "{} iterations", cal.iterations);
    // the result meets the criterion, the report says so, and it is what a new run gives
    let after = max_forces(&model, &run(&model, &opts).unwrap());
    for ((name, f), b) in after.iter().zip(&cal.bundles) {
        assert!(*f >= TAUT_N && *f <= MAX_N, "{name}: {f} N");
        assert_eq!(b.max_force_n, *f, "{name}");
        // whole steps of 1 % of the start
        assert!(
            (b.change_pct - b.change_pct.round()).abs() < 1e-9,
            "{name}: {} %",
            b.change_pct
        );
        assert_eq!(b.final_mm, l0(&model, name) * 1e3);
    }
    let by = |n: &str| cal.bundles.iter().find(|b| b.name == n).unwrap();
    assert!(
        by("aMCL").change_pct >= 1.0 && by("pLCL").change_pct <= -1.0,
        "{:?}",
        cal.bundles
    );
    assert_eq!(by("aMCL").initial_mm, tight * 1e3);
    // bundles that met the criterion from the start were left alone
    for b in ["iMCL", "pMCL", "sLCL"] {
        assert_eq!(by(b).change_pct, 0.0, "{b}");
    }
}

/// A calibration that runs out of runs says which bundles still miss the criterion, with their
/// largest forces, and how far the worst one is outside it.
#[test]
fn a_calibration_out_of_runs_names_the_bundles_outside_the_criterion() {
    let (mut model, opts) = shipped();
    let tight = l0(&model, "aMCL") * 0.92;
    set_l0(&mut model, "aMCL", tight);
    // the run the one calibration step starts from is the run it reports
    let before = max_forces(&model, &run(&model, &opts).unwrap());
    let e = calibrate(&mut model, &opts, 1, |_, _| {})
        .expect_err("one run cannot fix an 8 % too short bundle")
        .to_string();
    let outside: Vec<&(String, f64)> = before
        .iter()
        .filter(|(_, f)| *f > MAX_N || *f < TAUT_N)
        .collect();
    assert!(outside.len() >= 2 && outside[0].0 == "aMCL", "{before:?}");
    let worst = outside
        .iter()
        .map(|(_, f)| (f - MAX_N).max(TAUT_N - f))
        .fold(0.0, f64::max);
    assert!(e.starts_with(&format!("calibration (tka_balancing): did not converge at iteration 1: residual {worst:.3e} after 1 iterations")), "{e}");
    let listed: Vec<String> = outside
        .iter()
        .map(|(n, f)| format!("{n} {f:.1} N"))
        .collect();
    assert!(e.ends_with(&format!("(after the last run {} of 6 bundles are outside 1–50 N at their largest force over the flexion: {})", outside.len(), listed.join(", "))), "{e}");
}
