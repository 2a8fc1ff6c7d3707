//! `genu gaps`: each compartment's gap over the flexion under a tensioner's distraction, into
//! a CSV and its sidecar.

use super::args::{ModelArg, PlanArgs};
use crate::output::{check_writable, sidecar, write_with_sidecar};
use anyhow::Result;
use clap::Args;
use genu_core::scenario::gaps::run as run_gaps;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct GapsArgs {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    plan: PlanArgs,
    /// The distraction a compartment (N, above 0, at most 1000): a force pushing the tibia
    /// away from the femur along its axis at each compartment's paddle (its mean contact point
    /// of the undistracted flexion, on the tray's top).
    #[arg(long, default_value_t = 100.0, allow_negative_numbers = true)]
    distraction: f64,
    /// Output CSV: `driver_deg, medial_gap_mm, lateral_gap_mm` — each compartment's
    /// separation between the femoral component and the insert (left in place), 0 while the
    /// ligaments hold it loaded; a `<out>.json` sidecar with the distraction, the paddles and
    /// the extension (5–10°) and flexion (90°) gaps.
    #[arg(long)]
    out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

/// Runs `genu gaps`.
pub(super) fn run(a: GapsArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let source = a.model.source()?;
    let configuration = a.plan.resolve(&source)?.configuration;
    let build = || configuration.build(&source.text, &source.name, &source.base);
    let model = build()?;
    let t = Instant::now();
    let g = run_gaps(&build, a.distraction)?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let mut csv = String::from("driver_deg,medial_gap_mm,lateral_gap_mm\n");
    for r in &g.rows {
        csv.push_str(&format!(
            "{},{},{}\n",
            r.driver_deg, r.medial_gap_mm, r.lateral_gap_mm
        ));
    }
    let (ext, flex) = g.summary();
    let pair = |p: Option<(f64, f64)>| {
        p.map(|(m, l)| serde_json::json!({ "medial_mm": m, "lateral_mm": l, "medial_minus_lateral_mm": m - l }))
    };
    let meta = serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": crate::metadata::model_card(&model),
        "scenario": {
            "kind": "gaps under distraction",
            "distraction_N_per_compartment": a.distraction,
            "direction": "along the tibial axis, pushing the tibia away from the femur",
            "paddles_mm_tibia_frame": g.paddles_mm.iter().map(|p| [p.x, p.y, p.z]).collect::<Vec<_>>(),
            "gap": "each compartment contact's clearance (femoral component to insert), 0 while loaded",
        },
        "variation": configuration.levers,
        "releases_pct": configuration.releases_pct,
        "plan": a.plan.plan.as_ref().map(|p| p.display().to_string()),
        "summary": { "extension_5_10_deg": pair(ext), "flexion_90_deg": pair(flex) },
        "run": { "wall_ms": ms.round() },
    });
    write_with_sidecar(&a.out, csv.as_bytes(), &meta)?;
    let say = |what: &str, p: Option<(f64, f64)>| match p {
        Some((m, l)) => eprintln!(
            "{what}: medial {m:.2} mm, lateral {l:.2} mm (medial − lateral {:+.2} mm)",
            m - l
        ),
        None => eprintln!("{what}: not in the model's flexion"),
    };
    say("extension gap (5–10°)", ext);
    say("flexion gap (90°)", flex);
    eprintln!(
        "wrote {} ({} rows under {} N a compartment, {ms:.0} ms) and {}",
        a.out.display(),
        g.rows.len(),
        a.distraction,
        meta_path.display()
    );
    Ok(())
}
