//! The contact parameters' design of experiments (thesis §2.3.3) on the squat: each run is the
//! squat of the model with its levels set, scored by Welch's PSD of its tibiofemoral force
//! over 5–50 Hz, the same bit for bit for any number of threads.

use genu_core::analysis::welch::welch;
use genu_core::model::overrides::{apply, Override};
use genu_core::model::Model;
use genu_core::scenario::doe::{self, Design, Factor};
use genu_core::scenario::squat::{self, SquatOptions};

mod common;

const DAMPING: &str =
    "contact.tf_medial.max_damping_ns_per_mm+contact.tf_lateral.max_damping_ns_per_mm";

#[test]
fn each_run_is_the_squat_with_its_levels_scored_over_5_to_50_hz() {
    let (text, base) = common::shipped_model("squat_uc.toml");
    let factors: Vec<Factor> = vec![format!("{DAMPING}=125,1125").parse().unwrap()];
    let (signal, band_hz, welch_opts) = Design::scoring();
    let design = |threads| Design {
        text: &text,
        name: "squat_uc.toml",
        base: &base,
        factors: &factors,
        signal: signal.clone(),
        band_hz,
        welch: welch_opts,
        from_s: None,
        threads,
    };
    let count = std::sync::atomic::AtomicUsize::new(0);
    let two = doe::run(&design(2), &|_, total| {
        assert_eq!(total, 2);
        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    })
    .unwrap();
    assert_eq!(count.into_inner(), 2);
    let one = doe::run(&design(1), &|_, _| {}).unwrap();
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.levels, b.levels);
        assert_eq!(a.result.as_ref().unwrap(), b.result.as_ref().unwrap());
    }
    // the second run by hand: the file with both compartments' damping set, its squat, the
    // Welch PSD of its force from the setpoint's start (0.2 s)
    let set: Vec<Override> = DAMPING
        .split('+')
        .map(|p| Override {
            path: p.into(),
            value: 1125.0,
        })
        .collect();
    let model = Model::from_str(&apply(&text, "f", &set).unwrap(), "f", &base).unwrap();
    let sq = squat::run(&model, &SquatOptions::from_model(&model).unwrap()).unwrap();
    let (t, x) = (
        sq.record.values("time_s").unwrap(),
        sq.record.values("tf_force_N").unwrap(),
    );
    let from = t.iter().position(|&t| t >= 0.2 - 1e-9).unwrap();
    let p = welch(&x[from..], 200.0, welch_opts)
        .unwrap()
        .band_power(5.0, 50.0);
    let m = two[1].result.as_ref().unwrap();
    assert_eq!(m.band_power, p);
    assert_eq!(m.from_s, 0.2);
    assert!(m.flexion_end_deg >= 90.0 && m.end_s < 2.4);
    // the levels change the run: a third of the damping gives another spectrum
    assert_ne!(two[0].result.as_ref().unwrap().band_power, p);
    let best = doe::best(&two, 90.0).unwrap();
    let powers: Vec<f64> = two
        .iter()
        .map(|r| r.result.as_ref().unwrap().band_power)
        .collect();
    assert_eq!(
        powers[best],
        powers.iter().cloned().fold(f64::INFINITY, f64::min)
    );
}

#[test]
fn a_design_that_does_not_fit_the_model_is_refused_before_any_run() {
    let (text, base) = common::shipped_model("squat_uc.toml");
    let (tka, _) = common::shipped_model("tka_balancing.toml");
    let (signal, band_hz, welch) = Design::scoring();
    let err = |text: &str, f: &str| {
        let factors = vec![f.parse::<Factor>().unwrap()];
        doe::run(
            &Design {
                text,
                name: "m.toml",
                base: &base,
                factors: &factors,
                signal: signal.clone(),
                band_hz,
                welch,
                from_s: None,
                threads: 1,
            },
            &|_, _| panic!("no run may start"),
        )
        .unwrap_err()
        .to_string()
    };
    let e = err(&text, "contact.tf_middle.max_damping_ns_per_mm=1,2");
    assert!(
        e.contains("no [[contact]] is named 'tf_middle' (the file's: tf_medial, tf_lateral, pf)"),
        "{e}"
    );
    let e = err(&text, "contact.pf.law=1,2");
    assert!(
        e.contains("the field 'law' holds string, not a number"),
        "{e}"
    );
    // a field the loader does not know is its error, at the file's line
    let e = err(&text, "contact.pf.stifness=1,2");
    assert!(e.contains("stifness"), "{e}");
    let e = err(&text, "contact.pf.max_damping_ns_per_mm=-1");
    assert!(e.contains("max_damping_ns_per_mm"), "{e}");
    let e = err(&tka, "ligament.aMCL.stiffness_n_per_strain=1000");
    assert!(e.contains("has no squat"), "{e}");
}
