//! The varus/valgus stress test on the balanced TKA (±10 N·m at 5°, 30°, 60°, 90°).

mod common;
use genu_core::scenario::stress::{run, StressOptions};

/// A varus moment opens the lateral compartment alone and turns the tibia into varus; a
/// valgus moment the medial one and valgus; half the moment opens each less; without a pair
/// of named compartments, or at an angle off the model's grid, the test says what it needs.
#[test]
fn a_varus_moment_opens_the_lateral_side_and_a_valgus_one_the_medial() {
    let (text, base) = common::shipped_model("tka_balancing.toml");
    let name = "tka_balancing.toml";
    let full = run(
        &|| genu_core::model::Model::from_str(&text, name, &base),
        &StressOptions::default(),
    )
    .unwrap();
    assert_eq!(full.len(), 8);
    let half = run(
        &|| genu_core::model::Model::from_str(&text, name, &base),
        &StressOptions {
            moment_nm: 5.0,
            ..Default::default()
        },
    )
    .unwrap();
    for (r, h) in full.iter().zip(&half) {
        assert_eq!(
            (r.flexion_deg, r.moment_nm),
            (h.flexion_deg, 2.0 * h.moment_nm)
        );
        if r.moment_nm > 0.0 {
            assert!(r.opening_deg > 0.5, "{r:?}");
            assert!(
                r.lateral_opening_mm > 0.3 && r.medial_opening_mm == 0.0,
                "{r:?}"
            );
            assert!(h.lateral_opening_mm < r.lateral_opening_mm, "{h:?} {r:?}");
        } else {
            assert!(r.opening_deg < -0.5, "{r:?}");
            assert!(
                r.medial_opening_mm > 0.3 && r.lateral_opening_mm == 0.0,
                "{r:?}"
            );
            assert!(h.medial_opening_mm < r.medial_opening_mm, "{h:?} {r:?}");
        }
        assert!(h.opening_deg.abs() < r.opening_deg.abs() && h.opening_deg * r.opening_deg > 0.0);
    }
    let e = run(
        &|| genu_core::model::Model::from_str(&text, name, &base),
        &StressOptions {
            flexions_deg: vec![30.5],
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains(
            "30.5°: expected a driver angle of the model's flexion, 5° to 110° in steps of 1°"
        ),
        "{e}"
    );
    let renamed = text.replace("name = \"medial\"", "name = \"inner\"");
    let e = run(
        &|| genu_core::model::Model::from_str(&renamed, name, &base),
        &StressOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("needs a contact named with 'medial' and one with 'lateral'"),
        "{e}"
    );
    let e = run(
        &|| genu_core::model::Model::from_str(&text, name, &base),
        &StressOptions {
            moment_nm: 0.0,
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("expected a moment above 0 and at most 100 N·m"),
        "{e}"
    );
}
