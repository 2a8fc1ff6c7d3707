//! `genu report` and the app's Report button: one self-contained HTML file of a plan — the
//! plan and model card, the criteria with their Monte Carlo probabilities, the gaps and their
//! graph, the stress test, the compartment forces, the uncertainty bands, the tornado and the
//! objective — its figures embedded as PNG. The same inputs give the same bytes (no clock in
//! it). Research and education, not a medical device: the report says so at its top.

use crate::source::Source;
use anyhow::Result;
use base64::Engine;
use genu_core::model::Variation;
use genu_core::planning::balance::{evaluate_configuration, Problem};
use genu_core::planning::bands::{self, Spreads};
use genu_core::planning::criteria::{judge, Columns, Thresholds};
use genu_core::planning::objective::Weights;
use genu_core::planning::sensitivity::tornado;
use genu_core::planning::{Configuration, Plan};
use genu_core::scenario::{gaps, stress};
use std::fmt::Write;

/// The statement every report and plan carries.
pub const INTENDED_USE: &str = "Research and education only. genu is not a medical device: its numbers come from a model with uncertain parameters and must not decide a patient's treatment.";

/// What a report is of.
pub struct Input<'a> {
    /// The model.
    pub source: &'a Source,
    /// The configuration (levers, releases).
    pub configuration: &'a Configuration,
    /// The plan file it came from (its notes, objective, spreads), if any, and its path.
    pub plan: Option<(&'a Plan, String)>,
    /// Worker threads for the Monte Carlo and the tornado.
    pub threads: usize,
    /// Another plan to compare with, side by side (its configuration and its name).
    pub compare: Option<(&'a Configuration, String)>,
}

/// HTML-escapes `s`.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// An `<img>` of PNG bytes.
fn img(png: &[u8], alt: &str) -> String {
    format!(
        "<img alt=\"{}\" src=\"data:image/png;base64,{}\">",
        esc(alt),
        base64::engine::general_purpose::STANDARD.encode(png)
    )
}

/// The report's HTML; `step` is told what it is computing.
pub fn build(input: &Input, step: &dyn Fn(&str)) -> Result<String> {
    let src = input.source;
    let c = input.configuration;
    let (weights, spreads) = input
        .plan
        .as_ref()
        .map(|(p, _)| (p.objective, p.uncertainty))
        .unwrap_or((Weights::default(), Spreads::default()));
    let build = || c.build(&src.text, &src.name, &src.base);
    step("passive flexion");
    let model = build()?;
    let cols = Columns::of(&model)?;
    let problem = Problem {
        text: &src.text,
        name: &src.name,
        base: &src.base,
        start: c,
    };
    let evaluated = evaluate_configuration(&problem, &weights, c)?;
    let rec = &evaluated.record;
    let verdicts = judge(rec, &cols, &Thresholds::default());
    step("gaps");
    let g = gaps::run(&build, weights.gap_distraction_n)?;
    step("stress test");
    let st = stress::run(&build, &stress::StressOptions::default())?;
    step("uncertainty bands");
    let b = bands::run(
        &src.text,
        &src.name,
        &src.base,
        c,
        &spreads,
        input.threads,
        &bands::Quiet,
    )?;
    step("tornado");
    let t = tornado(&src.text, &src.name, &src.base, c, &spreads, input.threads)?;
    step("figures");
    let fig_forces = crate::planning_figures::compartments(
        rec,
        &cols.medial,
        &cols.lateral,
        "Compartment contact forces (N) over the flexion",
    )?;
    let fig_gaps = crate::planning_figures::gap_graph(&g)?;
    let fig_bands = crate::planning_figures::band_plot(&b, &cols.medial, &cols.lateral)?;
    let fig_tornado = crate::planning_figures::tornado_chart(&t, 12)?;

    let mut h = String::new();
    let title = format!("genu planning report — {}", model.name);
    write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>\
body{{font-family:sans-serif;max-width:980px;margin:2em auto;color:#222;line-height:1.4}}\
table{{border-collapse:collapse;margin:0.5em 0}}td,th{{border:1px solid #bbb;padding:3px 8px;text-align:left}}\
th{{background:#eee}}.use{{border:2px solid #b00;padding:0.6em;background:#fff4f4}}\
.met{{color:#070}}.unmet{{color:#b00;font-weight:bold}}img{{max-width:100%;display:block;margin:0.5em 0}}\
</style></head>\n<body data-figures=\"pending\">\n<h1>{}</h1>\n<p class=\"use\"><b>Intended use.</b> {}</p>\n",
        esc(&title),
        esc(&title),
        esc(INTENDED_USE)
    )?;
    // the plan
    h.push_str("<h2>Plan</h2>\n");
    if let Some((p, path)) = &input.plan {
        writeln!(
            h,
            "<p>Plan file: <code>{}</code>{}</p>",
            esc(path),
            if p.plan.notes.is_empty() {
                String::new()
            } else {
                format!(" — {}", esc(&p.plan.notes))
            }
        )?;
    }
    h.push_str("<table><tr><th>lever</th><th>value</th><th>positive means</th></tr>\n");
    for l in &Variation::LEVERS {
        let sp = if l.unit == "mm" { " " } else { "" };
        writeln!(
            h,
            "<tr><td>{}</td><td>{:+.1}{sp}{}</td><td>{}</td></tr>",
            l.name,
            l.get(&c.levers),
            l.unit,
            esc(l.positive)
        )?;
    }
    if c.levers.other_side {
        h.push_str("<tr><td>knee</td><td>the other</td><td>the model mirrored to the other knee</td></tr>\n");
    }
    h.push_str("</table>\n");
    let releases: Vec<String> = c
        .releases_pct
        .iter()
        .filter(|(_, p)| **p != 0.0)
        .map(|(b, p)| format!("{} {:+.1} %", esc(b), p))
        .collect();
    writeln!(
        h,
        "<p>Releases (zero-load length change; + = released): {}</p>",
        if releases.is_empty() {
            "none".to_string()
        } else {
            releases.join(", ")
        }
    )?;
    writeln!(
        h,
        "<p>Model: <b>{}</b> ({} knee), file <code>{}</code>, FNV-1a {:016x}. genu {} (genu-core {}).</p>",
        esc(&model.name),
        esc(&model.side),
        esc(&model.source),
        model.source_hash,
        env!("CARGO_PKG_VERSION"),
        env!("CARGO_PKG_VERSION")
    )?;
    // criteria
    h.push_str("<h2>Criteria</h2>\n<table><tr><th>criterion</th><th>this plan</th><th>why</th><th>probability (Monte Carlo)</th></tr>\n");
    for v in &verdicts {
        let p = b
            .probabilities
            .iter()
            .find(|(n, _)| n == v.name)
            .map_or(f64::NAN, |x| x.1);
        writeln!(
            h,
            "<tr><td>{}</td><td class=\"{}\">{}</td><td>{}</td><td>{:.1} %</td></tr>",
            v.name,
            if v.met { "met" } else { "unmet" },
            if v.met { "met" } else { "not met" },
            esc(&v.detail),
            p * 100.0
        )?;
    }
    writeln!(h, "</table>\n<p>Calibration: every bundle ≥ 1 N somewhere over 5–110°, none above 50 N (Guess &amp; Razu 2017). Clinical balance: medial–lateral contact force difference under 67 N (≈ 15 lbf) at 10°, 45° and 90°. No lift-off: both compartments ≥ 1 N throughout. The probability is the share of the {} samples that meet it ({} failed, counted as not meeting).</p>", b.spreads.samples, b.failed)?;
    // forces
    h.push_str("<h2>Compartment forces</h2>\n");
    h.push_str(&img(&fig_forces, "compartment forces over the flexion"));
    let drv = rec.values("driver_deg").unwrap_or_default();
    let (med, lat) = (
        rec.values(&cols.medial).unwrap_or_default(),
        rec.values(&cols.lateral).unwrap_or_default(),
    );
    h.push_str("<table><tr><th>flexion</th><th>medial (N)</th><th>lateral (N)</th><th>medial − lateral (N)</th></tr>\n");
    for deg in [10.0, 45.0, 90.0] {
        if let Some(i) = drv.iter().position(|&x| (x - deg).abs() < 1e-9) {
            writeln!(
                h,
                "<tr><td>{deg:.0}°</td><td>{:.1}</td><td>{:.1}</td><td>{:+.1}</td></tr>",
                med[i],
                lat[i],
                med[i] - lat[i]
            )?;
        }
    }
    h.push_str("</table>\n");
    // gaps
    let (ext, flex) = g.summary();
    writeln!(h, "<h2>Gaps</h2>\n<p>Each compartment's separation between the femoral component and the insert along the tibial axis under {:.0} N a compartment (a tensioner's paddle at its mean contact point).</p>", g.distraction_n)?;
    h.push_str("<table><tr><th></th><th>medial (mm)</th><th>lateral (mm)</th><th>medial − lateral (mm)</th></tr>\n");
    for (name, p) in [("extension (5–10°)", ext), ("flexion (90°)", flex)] {
        if let Some((m, l)) = p {
            writeln!(
                h,
                "<tr><td>{name}</td><td>{m:.2}</td><td>{l:.2}</td><td>{:+.2}</td></tr>",
                m - l
            )?;
        }
    }
    h.push_str("</table>\n");
    h.push_str(&img(&fig_gaps, "gap graph"));
    // stress test
    h.push_str("<h2>Varus/valgus stress test</h2>\n<table><tr><th>flexion</th><th>moment (N·m; + varus)</th><th>opening (°)</th><th>medial opening (mm)</th><th>lateral opening (mm)</th></tr>\n");
    for r in &st {
        writeln!(
            h,
            "<tr><td>{:.0}°</td><td>{:+.0}</td><td>{:+.2}</td><td>{:.2}</td><td>{:.2}</td></tr>",
            r.flexion_deg, r.moment_nm, r.opening_deg, r.medial_opening_mm, r.lateral_opening_mm
        )?;
    }
    h.push_str("</table>\n");
    // bands
    writeln!(
        h,
        "<h2>Uncertainty</h2>\n<p>{} samples (seed {}, ChaCha8: the same bands for any thread count). Each bundle's zero-load length ±{} %, stiffness ±{} % and each attachment coordinate ±{} mm, the 95 % range of a normal distribution (σ = spread / 2); spreads of the size probabilistic knee studies use (e.g. Smith et al. 2016, J Biomech Eng 138:021017; Baldwin et al. 2009, Comput Methods Biomech Biomed Engin 12:651; Rachmat et al. 2014, Med Eng Phys).</p>",
        b.spreads.samples, b.spreads.seed, b.spreads.l0_pct, b.spreads.stiffness_pct, b.spreads.attachment_mm
    )?;
    h.push_str(&img(&fig_bands, "uncertainty bands"));
    h.push_str("<h2>Sensitivity</h2>\n");
    h.push_str(&img(&fig_tornado, "tornado chart"));
    writeln!(
        h,
        "<table><tr><th>factor</th><th>low (N)</th><th>high (N)</th><th>effect (N)</th></tr>"
    )?;
    for bar in t.bars.iter().take(12) {
        writeln!(
            h,
            "<tr><td>{}</td><td>{:.1}</td><td>{:.1}</td><td>{:.1}</td></tr>",
            esc(&bar.factor),
            bar.low_n,
            bar.high_n,
            bar.effect_n
        )?;
    }
    writeln!(h, "</table>\n<p>RMS over the flexion of the medial − lateral contact force; the plan's own: {:.1} N. Levers ± a third of their range, bundles' zero-load length and stiffness ± the spreads; effect = the larger departure from the plan's value.</p>", t.nominal_n)?;
    // the other plan, side by side
    if let Some((other, label)) = &input.compare {
        step("comparison");
        let theirs = evaluate_configuration(&problem, &weights, other)?;
        let their_gaps = gaps::run(
            &|| other.build(&src.text, &src.name, &src.base),
            weights.gap_distraction_n,
        )?;
        writeln!(h, "<h2>Compared with {}</h2>", esc(label))?;
        h.push_str("<table><tr><th></th><th>this plan</th><th>compared plan</th><th>difference</th></tr>\n");
        for l in &Variation::LEVERS {
            let (a, b) = (l.get(&c.levers), l.get(&other.levers));
            if a == 0.0 && b == 0.0 {
                continue;
            }
            let sp = if l.unit == "mm" { " " } else { "" };
            writeln!(h, "<tr><td>{}</td><td>{a:+.1}{sp}{u}</td><td>{b:+.1}{sp}{u}</td><td>{:+.1}{sp}{u}</td></tr>", l.name, b - a, u = l.unit)?;
        }
        let bundles: std::collections::BTreeSet<&String> = c
            .releases_pct
            .keys()
            .chain(other.releases_pct.keys())
            .collect();
        for bname in bundles {
            let (a, b) = (
                c.releases_pct.get(bname).copied().unwrap_or(0.0),
                other.releases_pct.get(bname).copied().unwrap_or(0.0),
            );
            writeln!(
                h,
                "<tr><td>release {}</td><td>{a:+.1} %</td><td>{b:+.1} %</td><td>{:+.1} %</td></tr>",
                esc(bname),
                b - a
            )?;
        }
        for (va, vb) in evaluated.verdicts.iter().zip(&theirs.verdicts) {
            let word =
                |v: &genu_core::planning::criteria::Verdict| if v.met { "met" } else { "not met" };
            writeln!(
                h,
                "<tr><td>{}</td><td>{} — {}</td><td>{} — {}</td><td></td></tr>",
                va.name,
                word(va),
                esc(&va.detail),
                word(vb),
                esc(&vb.detail)
            )?;
        }
        writeln!(
            h,
            "<tr><td>objective (N)</td><td>{:.2}</td><td>{:.2}</td><td>{:+.2}</td></tr>",
            evaluated.terms.total,
            theirs.terms.total,
            theirs.terms.total - evaluated.terms.total
        )?;
        writeln!(
            h,
            "<tr><td>medial–lateral RMS (N)</td><td>{:.1}</td><td>{:.1}</td><td>{:+.1}</td></tr>",
            evaluated.terms.ml_rms_n,
            theirs.terms.ml_rms_n,
            theirs.terms.ml_rms_n - evaluated.terms.ml_rms_n
        )?;
        let (te, tf) = their_gaps.summary();
        for (name, a, b) in [
            ("extension gap M/L (mm)", ext, te),
            ("flexion gap M/L (mm)", flex, tf),
        ] {
            if let (Some((am, al)), Some((bm, bl))) = (a, b) {
                writeln!(h, "<tr><td>{name}</td><td>{am:.2} / {al:.2}</td><td>{bm:.2} / {bl:.2}</td><td>{:+.2} / {:+.2}</td></tr>", bm - am, bl - al)?;
            }
        }
        h.push_str("</table>\n");
        let fig = crate::planning_figures::compartments_pair(
            rec,
            &theirs.record,
            &cols.medial,
            &cols.lateral,
            ("this plan", "compared"),
        )?;
        h.push_str(&img(&fig, "both plans' compartment forces"));
    }
    // objective
    let tm = &evaluated.terms;
    writeln!(
        h,
        "<h2>Objective</h2>\n<p>J = {:.2} N: medial–lateral RMS {:.1} N × {}, bundles over {:.0} N {:.1} N × {}, lift-off shortfall under {:.0} N {:.2} N × {}, gap differences {:.2} mm × {}, movement {:.3} × {} N.</p>",
        tm.total, tm.ml_rms_n, weights.ml_difference, weights.bundle_limit_n, tm.over_limit_n, weights.bundles_over,
        weights.liftoff_n, tm.liftoff_n, weights.liftoff, tm.gap_mm, weights.gap_difference, tm.movement, weights.movement_n
    )?;
    h.push_str("<p>Quasi-static passive flexion, 5–110° of the driven angle in 1° steps (docs/validation.md has the model against the thesis).</p>\n");
    // a self-check for browsers and tests: the count of figures that decoded
    h.push_str("<script>window.addEventListener('load',function(){var n=0;document.querySelectorAll('img').forEach(function(i){if(i.complete&&i.naturalWidth>0)n++;});document.body.dataset.figures=n+' of '+document.images.length;});</script>\n");
    h.push_str("</body></html>\n");
    Ok(h)
}
