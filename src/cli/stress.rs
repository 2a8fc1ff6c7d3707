//! `genu stress`: the varus/valgus stress test (the clinical laxity exam) of one configuration
//! into a CSV and its sidecar.

use super::args::{ModelArg, PlanArgs};
use crate::output::{check_writable, sidecar, write_with_sidecar};
use anyhow::{anyhow, Result};
use clap::Args;
use genu_core::scenario::stress::{run as run_stress, StressOptions};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct StressArgs {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    plan: PlanArgs,
    /// The coronal moment's size (N·m, above 0, at most 100): each angle is tested at +M, a
    /// varus moment (the tibia's distal end pushed medially: the lateral side opens), and −M,
    /// valgus (the medial side opens), about the tibia's anteroposterior axis.
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
    moment: f64,
    /// Driver angles (deg, a comma list on the model's 1° grid; the model's flexion starts at
    /// 5°, the exam's 0°).
    #[arg(long, default_value = "5,30,60,90")]
    at: String,
    /// Output CSV: `flexion_deg` (the driver angle), `moment_Nm` (positive varus),
    /// `opening_deg` (the varus angle under the moment less without it, Grood–Suntay),
    /// `medial_opening_mm`, `lateral_opening_mm` (each compartment's separation between the
    /// femoral component and the insert, 0 where it stays loaded); a `<out>.json` sidecar.
    #[arg(long)]
    out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

/// Runs `genu stress`.
pub(super) fn run(a: StressArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let flexions_deg: Vec<f64> =
        a.at.split(',')
            .map(|x| {
                x.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| {
                        anyhow!(
                        "--at '{}': expected a comma list of angles in degrees, e.g. 5,30,60,90",
                        a.at
                    )
                    })
            })
            .collect::<Result<_>>()?;
    if flexions_deg.len() > 200 {
        return Err(anyhow!("--at: {} angles; at most 200", flexions_deg.len()));
    }
    let source = a.model.source()?;
    let configuration = a.plan.resolve(&source)?.configuration;
    let build = || configuration.build(&source.text, &source.name, &source.base);
    let model = build()?;
    let opts = StressOptions {
        flexions_deg,
        moment_nm: a.moment,
    };
    let t = Instant::now();
    let rows = run_stress(&build, &opts)?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let mut csv =
        String::from("flexion_deg,moment_Nm,opening_deg,medial_opening_mm,lateral_opening_mm\n");
    for r in &rows {
        csv.push_str(&format!(
            "{},{},{},{},{}\n",
            r.flexion_deg, r.moment_nm, r.opening_deg, r.medial_opening_mm, r.lateral_opening_mm
        ));
    }
    let meta = serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": crate::metadata::model_card(&model),
        "scenario": {
            "kind": "varus/valgus stress test",
            "moment_Nm": a.moment, "flexions_deg": opts.flexions_deg,
            "moment_axis": "the tibia's anteroposterior axis (its frame's x), turning with it; positive varus",
            "applied": "over the quasi-static passive flexion from its first angle, against the same flexion without it",
            "openings": "each compartment contact's clearance (femoral component to insert), 0 while loaded",
        },
        "variation": configuration.levers,
        "releases_pct": configuration.releases_pct,
        "plan": a.plan.plan.as_ref().map(|p| p.display().to_string()),
        "run": { "wall_ms": ms.round() },
    });
    write_with_sidecar(&a.out, csv.as_bytes(), &meta)?;
    for r in &rows {
        eprintln!(
            "{:>5.0}°  {:+5.1} N·m  opening {:+.2}°  medial {:.2} mm  lateral {:.2} mm",
            r.flexion_deg, r.moment_nm, r.opening_deg, r.medial_opening_mm, r.lateral_opening_mm
        );
    }
    eprintln!(
        "wrote {} ({} rows, {ms:.0} ms) and {}",
        a.out.display(),
        rows.len(),
        meta_path.display()
    );
    Ok(())
}
