//! `genu calibrate`: Guess & Razu tuning of the bundles' zero-load lengths, written as a
//! tuned copy of the model file.

use super::args::{to_dynamic, ModelArg, SolverArg};
use crate::output::{check_writable, write_atomic};
use anyhow::{Context, Result};
use clap::Args;
use genu_core::model::Model;
use genu_core::scenario::calibration;
use genu_core::scenario::passive_flexion::{FlexionOptions, Solver};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct CalibrateArgs {
    #[command(flatten)]
    pub(super) model: ModelArg,
    /// Where to write the tuned model file.
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Start every bundle at this strain (1; e.g. 0.03 = 3 %) in the knee's settled pose at
    /// the first angle (5°), Guess & Razu's start, instead of at the file's zero-load lengths.
    /// The shipped model is `genu calibrate --reference-strain 0.03` of itself.
    #[arg(long, value_name = "STRAIN")]
    pub(super) reference_strain: Option<f64>,
    /// Largest number of flexion runs.
    #[arg(long, default_value_t = 80, value_parser = clap::value_parser!(u64).range(1..=1000))]
    pub(super) max_iterations: u64,
    /// Solver of each flexion run (the dynamic one for a model whose quasi-static solve
    /// stalls; each run then takes seconds).
    #[arg(long, value_enum, default_value = "quasi-static")]
    pub(super) solver: SolverArg,
    /// Replace an existing output file.
    #[arg(long)]
    pub(super) force: bool,
}

/// Runs `genu calibrate`.
pub(super) fn run(a: CalibrateArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let source = a.model.source()?;
    let mut model = source.model(&Default::default())?;
    let opts = FlexionOptions::from_model(&model, a.solver.solver());
    let t = Instant::now();
    let stalled = |e| to_dynamic(opts.solver, e, "model", false);
    if let Some(eps) = a.reference_strain {
        let n = calibration::reference_strain_at_start(&mut model, &opts, eps, |step, worst| {
            eprintln!(
                "start, step {step}: largest strain error at {}° {worst:.1e}",
                opts.start_deg
            );
        })
        .map_err(stalled)?;
        eprintln!(
            "start: every bundle at strain {eps} in the settled pose at {}° ({n} solves)",
            opts.start_deg
        );
    }
    let cal = calibration::calibrate(
        &mut model,
        &opts,
        a.max_iterations as usize,
        |it, forces| {
            let s: Vec<String> = forces.iter().map(|(n, f)| format!("{n} {f:.1}")).collect();
            eprintln!("iteration {it}: largest forces (N): {}", s.join(", "));
        },
    )
    .map_err(stalled)?;
    let runs = if cal.iterations == 1 {
        "1 flexion run".to_string()
    } else {
        format!("{} flexion runs", cal.iterations)
    };
    let mut how = match a.reference_strain {
        Some(eps) => format!("genu calibrate --reference-strain {eps}"),
        None => "genu calibrate".to_string(),
    };
    if opts.solver == Solver::Dynamic {
        how.push_str(" --solver dynamic");
    }
    let tuned = model.text_with_zero_load_lengths(&format!("tuned by {how} ({runs})"));
    // the tuned file must load as it is
    Model::from_str(&tuned, &a.out.display().to_string(), &source.base)
        .context("the tuned model does not load")?;
    write_atomic(&a.out, tuned.as_bytes())?;
    println!("bundle   l0_initial_mm   l0_final_mm   change_%   max_force_N");
    for b in &cal.bundles {
        println!(
            "{:<8} {:>13.3} {:>13.3} {:>10.1} {:>13.1}",
            b.name, b.initial_mm, b.final_mm, b.change_pct, b.max_force_n
        );
    }
    println!(
        "{runs}, {:.2} s; wrote {}",
        t.elapsed().as_secs_f64(),
        a.out.display()
    );
    Ok(())
}
