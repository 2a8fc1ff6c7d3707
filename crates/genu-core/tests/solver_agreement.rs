//! The quasi-static and the dynamic passive flexion of the TKA model agree at every angle
//! within 5% or 3 N on every force curve, except within ±2° of a lift-off (issue 3).
//!
//! The two solvers contain the same model except for two quasi-static decisions
//! (solve/quasi_static.rs): no viscous damping, and friction without its stiction peak
//! (μ_s = μ_d). To test the solvers rather than those decisions, the friction here is the
//! shipped model's with μ_s set to μ_d in both runs. With the thesis's stiction peak in the
//! dynamic run only, the bundle forces and the total contact still agree within the
//! tolerance; the medial/lateral split differs by up to ≈ 8 N, mostly between 8° and 34° (docs/validation.md).

use genu_core::model::Model;
use genu_core::record::Record;
use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
use std::path::Path;

fn both(text: &str) -> (Record, Record) {
    let base = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models");
    let model = Model::from_str(text, "tka_balancing.toml", &base).unwrap();
    let qs = run(
        &model,
        &FlexionOptions::from_model(&model, Solver::QuasiStatic),
    )
    .unwrap();
    let dy = run(&model, &FlexionOptions::from_model(&model, Solver::Dynamic)).unwrap();
    (qs, dy)
}

fn liftoffs(r: &Record, col: &str) -> Vec<f64> {
    let f = r.values(col).unwrap();
    let a = r.values("driver_deg").unwrap();
    (1..f.len())
        .filter(|&k| (f[k - 1] >= 1.0) != (f[k] >= 1.0))
        .map(|k| a[k])
        .collect()
}

fn compare(qs: &Record, dy: &Record, cols: &[String]) {
    assert_eq!(qs.rows.len(), dy.rows.len());
    let angles = qs.values("driver_deg").unwrap();
    for c in cols {
        let (a, b) = (qs.values(c).unwrap(), dy.values(c).unwrap());
        let mut near = liftoffs(qs, c);
        near.extend(liftoffs(dy, c));
        for k in 0..a.len() {
            if near.iter().any(|l| (angles[k] - l).abs() <= 2.0) {
                continue;
            }
            let tol = (0.05 * a[k].abs()).max(3.0);
            assert!(
                (a[k] - b[k]).abs() <= tol,
                "{c} at {}°: quasi-static {:.2} N, dynamic {:.2} N",
                angles[k],
                a[k],
                b[k]
            );
        }
    }
}

fn force_columns(r: &Record) -> Vec<String> {
    r.columns
        .iter()
        .filter(|c| c.ends_with("_force_N") || c.ends_with("_contact_N"))
        .cloned()
        .collect()
}

#[test]
fn quasi_static_and_dynamic_agree_on_every_force_curve() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml"),
    )
    .unwrap();
    let same_friction = text.replace(
        "friction = { static = 0.03, dynamic = 0.01 }",
        "friction = { static = 0.01, dynamic = 0.01 }",
    );
    assert_ne!(text, same_friction);
    let (qs, dy) = both(&same_friction);
    compare(&qs, &dy, &force_columns(&qs));
}

#[test]
fn with_the_stiction_peak_bundles_and_total_still_agree() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml"),
    )
    .unwrap();
    let (qs, dy) = both(&text);
    let cols: Vec<String> = force_columns(&qs)
        .into_iter()
        .filter(|c| c.ends_with("_force_N") || c == "total_contact_N")
        .collect();
    compare(&qs, &dy, &cols);
}
