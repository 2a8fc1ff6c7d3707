//! `genu simulate`: the passive flexion of one configuration into a CSV and its sidecar.

use super::args::{to_dynamic, ModelArg, PlanArgs, RunSolverArg};
use crate::metadata::{metadata, solver_name};
use crate::output::{check_writable, sidecar, write_with_sidecar};
use anyhow::Result;
use clap::Args;
use genu_core::scenario::passive_flexion::{self, FlexionOptions, Hooks, Solver};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct SimulateArgs {
    #[command(flatten)]
    pub(super) model: ModelArg,
    #[command(flatten)]
    pub(super) plan: PlanArgs,
    /// Solver.
    #[arg(long, value_enum, default_value = "quasi-static")]
    pub(super) solver: RunSolverArg,
    /// Output CSV (a `<out>.json` sidecar records version, model hash and settings).
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Threads the flexion may use (default: all cores): with two or more, a helper thread
    /// evaluates every second mesh contact beside the others (the medial compartment beside
    /// the lateral). The numbers are the same, bit for bit, for any count.
    #[arg(long)]
    pub(super) threads: Option<usize>,
    /// Replace existing output files.
    #[arg(long)]
    pub(super) force: bool,
}

/// Runs `genu simulate`.
pub(super) fn run(a: SimulateArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let source = a.model.source()?;
    let resolved = a.plan.resolve(&source)?;
    let configuration = &resolved.configuration;
    let model = configuration.build(&source.text, &source.name, &source.base)?;
    let threads = super::args::threads(a.threads)?;
    let first = FlexionOptions {
        threads,
        ..FlexionOptions::from_model(&model, a.solver.first())
    };
    // where the quasi-static solver fails (`--solver auto`), the dynamic one stands in
    let standin = (a.solver == RunSolverArg::Auto).then(|| FlexionOptions {
        threads,
        ..FlexionOptions::from_model(&model, Solver::Dynamic)
    });
    let t = Instant::now();
    let hooks = Hooks {
        begin: |_: &FlexionOptions, failure: Option<&genu_core::Error>| {
            if let Some(e) = failure {
                eprintln!("genu: {e}\n  the dynamic solver stands in (--solver auto)");
            }
        },
        cancelled: |_| {
            super::injected_fault();
            false
        },
    };
    let flexion = passive_flexion::run_with(&model, &first, standin.as_ref(), &hooks);
    let opts = flexion.opts;
    let fallback = flexion.first_failure.as_ref().map(|e| e.to_string());
    let record = flexion
        .into_record()
        .map_err(|e| to_dynamic(opts.solver, e, "configuration", true))?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let mut run = serde_json::json!({
        "variation": configuration.levers,
        "releases_pct": configuration.releases_pct,
        "plan": a.plan.plan.as_ref().map(|p| p.display().to_string()),
    });
    if a.solver == RunSolverArg::Auto {
        run["solver_requested"] = "auto".into();
        run["quasi_static_failure"] = fallback.into();
    }
    let meta = metadata(&model, &opts, run);
    write_with_sidecar(&a.out, record.to_csv().as_bytes(), &meta)?;
    eprintln!(
        "wrote {} ({} rows; {} solver, {ms:.0} ms) and {}",
        a.out.display(),
        record.rows.len(),
        solver_name(opts.solver),
        meta_path.display()
    );
    Ok(())
}
