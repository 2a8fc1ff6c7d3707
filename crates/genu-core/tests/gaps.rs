//! Flexion gaps under distraction on the balanced TKA (tensioners' 50–200 N a compartment).

mod common;
use genu_core::scenario::gaps::run;

/// A stronger distraction opens each compartment at least as far at every angle, no gap is
/// negative, and the summary reads the
/// rows; a force out of range is refused.
#[test]
fn a_stronger_distraction_opens_each_compartment_further() {
    let (text, base) = common::shipped_model("tka_balancing.toml");
    let runs: Vec<_> = [50.0, 100.0, 200.0]
        .iter()
        .map(|&f| {
            run(
                &|| genu_core::model::Model::from_str(&text, "tka", &base),
                f,
            )
            .unwrap()
        })
        .collect();
    assert_eq!(runs[0].rows.len(), 106);
    assert_eq!(runs[0].paddles_mm, runs[2].paddles_mm);
    for w in runs.windows(2) {
        for (a, b) in w[0].rows.iter().zip(&w[1].rows) {
            assert_eq!(a.driver_deg, b.driver_deg);
            assert!(a.medial_gap_mm >= 0.0 && a.lateral_gap_mm >= 0.0);
            assert!(b.medial_gap_mm >= a.medial_gap_mm - 1e-6, "{a:?} {b:?}");
            assert!(b.lateral_gap_mm >= a.lateral_gap_mm - 1e-6, "{a:?} {b:?}");
        }
    }
    // 200 N a compartment opens the medial side over the whole flexion
    assert!(
        runs[2].rows.iter().all(|r| r.medial_gap_mm > 0.1),
        "{:?}",
        runs[2].rows
    );
    let (ext, flex) = runs[2].summary();
    let (ext, flex) = (ext.unwrap(), flex.unwrap());
    let r90 = runs[2].rows.iter().find(|r| r.driver_deg == 90.0).unwrap();
    assert_eq!(flex, (r90.medial_gap_mm, r90.lateral_gap_mm));
    let first: Vec<_> = runs[2]
        .rows
        .iter()
        .filter(|r| r.driver_deg <= 10.0)
        .collect();
    assert_eq!(first.len(), 6);
    let mean = first.iter().map(|r| r.medial_gap_mm).sum::<f64>() / 6.0;
    assert!((ext.0 - mean).abs() < 1e-12);
    let e = run(
        &|| genu_core::model::Model::from_str(&text, "tka", &base),
        0.0,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("expected a force above 0 and at most 1000 N a compartment"),
        "{e}"
    );
}
