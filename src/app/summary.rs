//! Summary: largest bundle force and where, largest medial–lateral difference and where,
//! loads at 10°, 45° and 90°, lift-off ranges, the calibration criterion and the clinical
//! balance criterion with their verdicts, and the simulation time.

use super::plots::{liftoff_ranges, ranges_text};
use super::{ForceUnit, Shown};

/// The numbers the summary shows, in N and degrees.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// (bundle, force N, flexion deg) of the largest bundle force.
    pub largest_bundle: (String, f64, f64),
    /// (difference N, flexion deg) of the largest |medial − lateral|.
    pub largest_ml: (f64, f64),
    /// (flexion deg, medial, lateral, total) at 10°, 45°, 90°.
    pub loads: Vec<(f64, f64, f64, f64)>,
    /// Every bundle ≥ 1 N somewhere and none above 50 N.
    pub calibration_ok: bool,
    /// Medial–lateral difference < 67 N at 10°, 45° and 90°.
    pub balance_ok: bool,
}

/// Computes the summary of a result.
pub fn summarise(s: &Shown) -> Summary {
    let r = &s.record;
    let flex = r.values("flexion_deg").unwrap_or_default();
    let drv = r.values("driver_deg").unwrap_or_default();
    let mut largest = (String::new(), 0.0, 0.0);
    let mut calibration_ok = true;
    for b in super::plots::bundle_names(r) {
        let c = format!("{b}_force_N");
        let f = r.values(&c).unwrap_or_default();
        let (k, m) = f
            .iter()
            .enumerate()
            .fold((0, 0.0), |a, (k, &x)| if x > a.1 { (k, x) } else { a });
        calibration_ok &= (1.0..=50.0).contains(&m);
        if m > largest.1 {
            largest = (b.clone(), m, flex.get(k).copied().unwrap_or(0.0));
        }
    }
    let m = r.values("medial_contact_N").unwrap_or_default();
    let l = r.values("lateral_contact_N").unwrap_or_default();
    let t = r.values("total_contact_N").unwrap_or_default();
    let (k, d) = m
        .iter()
        .zip(&l)
        .map(|(a, b)| (a - b).abs())
        .enumerate()
        .fold((0, 0.0), |a, (k, x)| if x > a.1 { (k, x) } else { a });
    let at = |deg: f64| drv.iter().position(|&x| (x - deg).abs() < 1e-9);
    let loads: Vec<(f64, f64, f64, f64)> = [10.0, 45.0, 90.0]
        .iter()
        .filter_map(|&deg| at(deg).map(|i| (deg, m[i], l[i], t[i])))
        .collect();
    let balance_ok = loads.iter().all(|(_, a, b, _)| (a - b).abs() < 67.0);
    Summary {
        largest_bundle: largest,
        largest_ml: (d, flex.get(k).copied().unwrap_or(0.0)),
        loads,
        calibration_ok,
        balance_ok,
    }
}

/// Draws the summary panel.
pub fn ui(
    ui: &mut egui::Ui,
    current: Option<&Shown>,
    _baseline: Option<&Shown>,
    error: Option<&str>,
    unit: ForceUnit,
    hide_timing: bool,
) {
    ui.heading("Summary");
    if let Some(e) = error {
        ui.colored_label(
            egui::Color32::from_rgb(190, 30, 30),
            format!("The last run failed: {e}"),
        );
        ui.label(if current.is_some() {
            "Showing the last good result."
        } else {
            "No run has succeeded yet."
        });
    }
    let Some(s) = current else { return };
    let k = unit.per_newton();
    let u = unit.symbol();
    let v = s.request.variation;
    ui.label(format!(
        "Varus {:+.1}°, slope {:+.1}°, insert {:+.1} mm",
        v.varus_deg, v.slope_deg, v.thickness_mm
    ));
    if v.moves_femoral() || v.tibial_rotation_deg != 0.0 {
        ui.label(format!(
            "Tibial rotation {:+.1}°; femoral rotation {:+.1}°, flexion {:+.1}°, distal {:+.1} mm, posterior {:+.1} mm",
            v.tibial_rotation_deg, v.femoral_rotation_deg, v.femoral_flexion_deg, v.distal_resection_mm, v.posterior_resection_mm
        ));
    }
    let sum = summarise(s);
    ui.separator();
    let (b, f, a) = &sum.largest_bundle;
    ui.label(format!(
        "Largest bundle force: {b} {:.1} {u} at {a:.0}°",
        f * k
    ));
    ui.label(format!(
        "Largest medial–lateral difference: {:.1} {u} at {:.0}°",
        sum.largest_ml.0 * k,
        sum.largest_ml.1
    ));
    ui.separator();
    egui::Grid::new("loads").striped(true).show(ui, |ui| {
        ui.label("driver");
        ui.label(format!("medial ({u})"));
        ui.label(format!("lateral ({u})"));
        ui.label(format!("total ({u})"));
        ui.end_row();
        for (deg, m, l, t) in &sum.loads {
            ui.label(format!("{deg:.0}°"));
            ui.label(format!("{:.1}", m * k));
            ui.label(format!("{:.1}", l * k));
            ui.label(format!("{:.1}", t * k));
            ui.end_row();
        }
    });
    ui.separator();
    for (side, col) in [
        ("Medial", "medial_contact_N"),
        ("Lateral", "lateral_contact_N"),
    ] {
        let r = liftoff_ranges(s, col);
        let text = if r.is_empty() {
            "none".to_string()
        } else {
            ranges_text(&r)
        };
        ui.label(format!("{side} lift-off (< 1 N): {text}"));
    }
    ui.separator();
    let verdict = |ok: bool| if ok { "met" } else { "not met" };
    ui.label(format!(
        "Calibration criterion (every bundle ≥ 1 N somewhere, none above 50 N): {}",
        verdict(sum.calibration_ok)
    ));
    ui.label(format!(
        "Clinical balance (medial–lateral difference < 67 N ≈ 15 lbf at 10°, 45°, 90°): {}",
        verdict(sum.balance_ok)
    ));
    ui.separator();
    if let Some(why) = &s.fallback {
        ui.colored_label(egui::Color32::from_rgb(170, 100, 0), "Solver: dynamic — the quasi-static solver did not converge here")
            .on_hover_text(format!("{why}\nThe dynamic solver (10 s drive after 0.5 s settling) ran the same flexion; the two agree within 5 % or 3 N on the bundle and total forces (docs/validation.md)."));
    }
    if hide_timing {
        ui.label("Simulation time: (hidden)");
    } else {
        ui.label(format!("Simulation time: {:.0} ms", s.ms));
    }
    ui.separator();
    ui.small(format!(
        "genu {} · {}",
        env!("CARGO_PKG_VERSION"),
        configuration(&s.request)
    ));
}

/// The configuration in words: implant position and any soft-tissue release.
pub fn configuration(req: &crate::runner::Request) -> String {
    let v = req.variation;
    let mut text = format!(
        "TKA balancing · varus {:+.1}° · slope {:+.1}° · insert {:+.1} mm",
        v.varus_deg, v.slope_deg, v.thickness_mm
    );
    for l in &genu_core::model::Variation::LEVERS[3..] {
        let x = l.get(&v);
        if x != 0.0 {
            let sp = if l.unit == "mm" { " " } else { "" };
            text.push_str(&format!(" · {} {x:+.1}{sp}{}", l.name, l.unit));
        }
    }
    for (b, pct) in req.release_pct.iter().filter(|(_, p)| *p != 0.0) {
        text.push_str(&format!(" · {b} l0 {pct:+.1} %"));
    }
    text
}
