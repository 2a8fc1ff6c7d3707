//! Planning on the shipped TKA model: auto-balance against a brute-force scan of the same
//! objective, impossible ranges, the Monte Carlo bands (zero spread gives the deterministic
//! curve; any thread count the same bits) and the tornado against hand runs.

mod common;
use genu_core::model::Variation;
use genu_core::planning::balance::{balance, evaluate_configuration, Free, Problem, Settings};
use genu_core::planning::bands::{self, Quiet, Spreads};
use genu_core::planning::objective::Weights;
use genu_core::planning::sensitivity::tornado;
use genu_core::planning::Configuration;
use std::path::Path;

fn text() -> String {
    common::shipped_model("tka_balancing.toml").0
}

fn problem<'a>(text: &'a str, start: &'a Configuration) -> Problem<'a> {
    Problem {
        text,
        name: "tka_balancing.toml",
        base: Path::new("."),
        start,
    }
}

fn varus(deg: f64) -> Configuration {
    Configuration::of(Variation {
        varus_deg: deg,
        ..Default::default()
    })
}

/// From a 2° varus tray with varus free, auto-balance proposes ≈ −2° of change: the
/// minimum of the same objective found by a brute-force scan at 0.02° steps, to 0.1°, and
/// (rounded to 0.1°) the best of the scan's 0.1° grid.
#[test]
fn auto_balance_undoes_a_varus_tray_to_the_scans_optimum() {
    let text = text();
    let start = varus(2.0);
    let p = problem(&text, &start);
    let w = Weights::default();
    let free = Free::parse_list("varus").unwrap();
    let proposal = balance(
        &p,
        &Settings {
            free: &free,
            weights: w,
            max_evaluations: 200,
        },
    )
    .unwrap();
    let proposed = proposal.proposed.configuration.levers.varus_deg;
    // the scan: the objective at −1 … 2° in 0.02° steps
    let scan: Vec<(f64, f64)> = (0..=150)
        .map(|k| {
            let v = -1.0 + 0.02 * k as f64;
            (
                v,
                evaluate_configuration(&p, &w, &varus(v))
                    .unwrap()
                    .terms
                    .total,
            )
        })
        .collect();
    let best = scan
        .iter()
        .cloned()
        .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    assert!(
        (proposed - best.0).abs() <= 0.1,
        "proposed {proposed:.3}°, the scan's minimum {:.2}° ({:.2} N)",
        best.0,
        best.1
    );
    assert!(
        (proposed - 2.0 + 2.0).abs() < 0.75,
        "change {:.2}°",
        proposed - 2.0
    );
    // the proposal is rounded to 0.1°: it is the best of the scan's 0.1° grid points
    let on_grid = scan
        .iter()
        .step_by(5)
        .cloned()
        .fold((0.0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    assert!(
        proposal.proposed.terms.total <= on_grid.1 + 1e-6,
        "{} vs {on_grid:?}",
        proposal.proposed.terms.total
    );
    assert!(proposal.proposed.terms.total < 0.5 * proposal.start.terms.total);
    assert!(proposal.unmet().is_empty(), "{:?}", proposal.unmet());
    assert!(!proposal.start.verdicts[1].met || !proposal.start.verdicts[2].met);
    assert!(proposal.evaluations <= 202 && proposal.failed == 0);
}

/// Three levers from a knee put off balance by two of them: the proposal meets every
/// criterion and lowers the objective below the baseline's (movement counted from the start).
#[test]
fn auto_balance_with_three_levers_meets_the_criteria() {
    let text = text();
    let start = Configuration::of(Variation {
        varus_deg: -1.5,
        femoral_rotation_deg: 1.5,
        ..Default::default()
    });
    let p = problem(&text, &start);
    let free = Free::parse_list("varus,slope=-3:3,femoral-rotation").unwrap();
    let proposal = balance(
        &p,
        &Settings {
            free: &free,
            weights: Weights::default(),
            max_evaluations: 400,
        },
    )
    .unwrap();
    assert!(
        proposal.unmet().is_empty(),
        "{:?}",
        proposal.proposed.verdicts
    );
    assert!(proposal.proposed.terms.total < 0.4 * proposal.start.terms.total);
    let c = &proposal.proposed.configuration.levers;
    assert!(c.slope_deg.abs() <= 3.0);
    assert_eq!(c.thickness_mm, 0.0, "a lever not free stays");
}

/// A range that holds no balanced knee: the proposal is the best inside it and names the
/// criteria no point of the range meets, with their numbers.
#[test]
fn an_impossible_range_names_the_binding_criteria() {
    let text = text();
    let start = varus(4.0);
    let p = problem(&text, &start);
    let free = Free::parse_list("varus=3:6").unwrap();
    let proposal = balance(
        &p,
        &Settings {
            free: &free,
            weights: Weights::default(),
            max_evaluations: 100,
        },
    )
    .unwrap();
    let v = proposal.proposed.configuration.levers.varus_deg;
    assert!((3.0..=3.05).contains(&v), "the bound nearest balance: {v}");
    let unmet: Vec<&str> = proposal.unmet().iter().map(|v| v.name).collect();
    assert!(unmet.contains(&"clinical balance"), "{unmet:?}");
    let detail = &proposal.unmet()[0].detail;
    assert!(detail.contains(" N"), "{detail}");
}

/// With every spread 0 the bands collapse onto the deterministic curve, bit for bit, and each
/// criterion's probability is the deterministic verdict (0 or 1).
#[test]
fn zero_spread_bands_are_the_deterministic_curve() {
    let text = text();
    let spreads = Spreads {
        samples: 8,
        ..Spreads::ZERO
    };
    let b = bands::run(
        &text,
        "tka.toml",
        Path::new("."),
        &Configuration::default(),
        &spreads,
        2,
        &Quiet,
    )
    .unwrap();
    assert_eq!(b.failed, 0);
    for band in &b.bands {
        assert_eq!(band.p5, band.nominal, "{}", band.name);
        assert_eq!(band.p50, band.nominal, "{}", band.name);
        assert_eq!(band.p95, band.nominal, "{}", band.name);
    }
    for (name, p) in &b.probabilities {
        assert_eq!(*p, 1.0, "{name}: the balanced knee meets every criterion");
    }
}

/// The same seed gives the same bands for 1 and 2 threads, bit for bit; another seed gives
/// others; the bands are ordered and widen with the spreads.
#[test]
fn bands_are_reproducible_for_any_thread_count_and_ordered() {
    let text = text();
    let run = |spreads: &Spreads, threads| {
        bands::run(
            &text,
            "tka.toml",
            Path::new("."),
            &Configuration::default(),
            spreads,
            threads,
            &Quiet,
        )
        .unwrap()
    };
    let s = Spreads {
        samples: 24,
        ..Spreads::default()
    };
    let (one, two) = (run(&s, 1), run(&s, 2));
    assert_eq!(one.to_csv(), two.to_csv());
    assert_eq!(one.probabilities, two.probabilities);
    let other = run(&Spreads { seed: 2, ..s }, 2);
    assert_ne!(one.to_csv(), other.to_csv());
    let d = one.band("ml_difference_N").unwrap();
    assert!(d
        .p5
        .iter()
        .zip(&d.p50)
        .zip(&d.p95)
        .all(|((a, b), c)| a <= b && b <= c));
    let width = |b: &bands::Bands| {
        let d = b.band("medial_contact_N").unwrap();
        d.p95.iter().zip(&d.p5).map(|(h, l)| h - l).sum::<f64>() / d.p5.len() as f64
    };
    let narrow = run(
        &Spreads {
            l0_pct: 1.0,
            stiffness_pct: 2.0,
            attachment_mm: 0.4,
            ..s
        },
        2,
    );
    assert!(
        width(&one) > 2.0 * width(&narrow),
        "{} vs {}",
        width(&one),
        width(&narrow)
    );
    assert!(width(&narrow) > 0.0);
}

/// The tornado's varus bar is the RMS difference at ±2° run by hand (its effect the larger
/// departure from the plan's value), and varus outranks slope.
#[test]
fn the_tornado_bar_is_the_hand_run_and_ranks_varus_above_slope() {
    let text = text();
    let t = tornado(
        &text,
        "tka.toml",
        Path::new("."),
        &Configuration::default(),
        &Spreads::default(),
        2,
    )
    .unwrap();
    let rms = |c: &Configuration| {
        let p = Problem {
            text: &text,
            name: "tka.toml",
            base: Path::new("."),
            start: c,
        };
        evaluate_configuration(&p, &Weights::default(), c)
            .unwrap()
            .terms
            .ml_rms_n
    };
    let bar = t.bars.iter().find(|b| b.factor == "varus ±2°").unwrap();
    assert_eq!(bar.low_n, rms(&varus(-2.0)));
    assert_eq!(bar.high_n, rms(&varus(2.0)));
    assert_eq!(t.nominal_n, rms(&Configuration::default()));
    let rank = |f: &str| t.bars.iter().position(|b| b.factor.starts_with(f)).unwrap();
    assert!(rank("varus") < rank("slope"), "{:?}", t.bars);
    assert!(t.bars.windows(2).all(|w| w[0].effect_n >= w[1].effect_n));
    assert_eq!(bar.effect_n, bar.high_n - t.nominal_n);
    // 9 levers and 6 bundles × (l0, stiffness)
    assert_eq!(t.bars.len(), 9 + 12);
}
