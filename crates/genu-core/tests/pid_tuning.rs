//! Tuning the squat's controller by the thesis's rules (§2.4) on the model itself.

use genu_core::control::tuning::GainSearch;
use genu_core::model::Model;
use genu_core::scenario::pid_tuning::{tune, Rule};
use genu_core::scenario::squat::{run, SquatOptions};

mod common;

fn uc() -> (String, std::path::PathBuf) {
    common::shipped_model("squat_uc.toml")
}

/// The tendon rule on the UC squat: the gains found track within 1 % of the hip's travel
/// (their own run, from the tuned file, says so), the largest K_p tried below them does not,
/// the two within the search's 5 %; K_d = K_p · 10⁻³ s and K_i = 5 N/(mm·s).
#[test]
fn the_tendon_rule_finds_the_least_gain_tracking_within_one_percent() {
    let (text, base) = uc();
    let steps = std::cell::Cell::new(0);
    let t = tune(
        &text,
        "squat_uc.toml",
        &base,
        Rule::Tendon {
            percent_of_travel: 1.0,
        },
        None,
        &|i, _| {
            assert_eq!(i, steps.get());
            steps.set(i + 1);
        },
    )
    .unwrap();
    assert_eq!(t.before.kp_n_per_mm, 300.0);
    let g = t.gains;
    assert!((g.kd_n_s_per_mm - g.kp_n_per_mm * 1e-3).abs() < 1e-12);
    assert_eq!(g.ki_n_per_mm_s, 5.0);
    let below = t
        .trials
        .iter()
        .filter(|x| !x.holds)
        .map(|x| x.gains.kp_n_per_mm)
        .fold(0.0, f64::max);
    assert!(below < g.kp_n_per_mm && g.kp_n_per_mm / below - 1.0 <= 0.05);
    for x in &t.trials {
        assert_eq!(x.holds, x.measure < 1.0);
        assert_eq!(x.holds, x.gains.kp_n_per_mm >= g.kp_n_per_mm, "monotone");
    }
    // the tuned file: the gains in place, and its squat within 1 %
    let tuned = t.tuned_text(&text, "squat_uc.toml", "a test").unwrap();
    assert!(tuned.starts_with("# controller 'quadriceps' tuned by a test: K_p "));
    assert_eq!(tuned.lines().count(), text.lines().count() + 1);
    let m = Model::from_str(&tuned, "tuned.toml", &base).unwrap();
    let c = m.controller("quadriceps").unwrap();
    assert!((c.pid.kp - g.kp_n_per_mm * 1e3).abs() < 1e-9 * c.pid.kp);
    let sq = run(&m, &SquatOptions::from_model(&m).unwrap()).unwrap();
    let pct = sq.tracking().percent_of_travel();
    assert!(pct < 1.0, "{pct} %");
    let found = t.trials.iter().find(|x| x.gains == g).unwrap();
    assert_eq!(found.measure, pct, "the tuned file runs as its trial did");
}

/// Continuous cycling on the squat's leg: with K_i = K_d = 0 the held hip's error decays at
/// every gain up to the search's top (the plant is second order and damped), so there is no
/// ultimate gain: the tuning says so, with the ratios it measured, rather than inventing one.
#[test]
fn continuous_cycling_on_a_damped_loop_says_there_is_no_ultimate_gain() {
    let (text, base) = uc();
    let e = tune(
        &text,
        "squat_uc.toml",
        &base,
        Rule::ZieglerNichols { hold_s: 0.5 },
        Some(GainSearch {
            start: 300.0,
            factor: 4.0,
            min: 3.0,
            max: 20_000.0,
            rel_tol: 0.05,
        }),
        &|_, _| {},
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("no sustained oscillation up to K_p = 20000.0000 N/mm")
            && e.contains("300.0000 N/mm: 0.")
            && e.contains("use the tendon rule"),
        "{e}"
    );
    let e = tune(
        &text,
        "squat_uc.toml",
        &base,
        Rule::Tendon {
            percent_of_travel: 0.0,
        },
        None,
        &|_, _| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("expected a positive share of the travel"), "{e}");
}
