//! `genu report`: one self-contained HTML report of a plan ([`crate::report`]).

use super::args::{ModelArg, PlanArgs};
use crate::output::{check_writable, write_atomic};
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct ReportArgs {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    plan: PlanArgs,
    /// Another plan file to compare with, side by side (levers, criteria, objective, gaps
    /// tabled; the compartment forces overlaid).
    #[arg(long)]
    compare: Option<PathBuf>,
    /// Worker threads for the Monte Carlo and the tornado (default: all cores; the report is
    /// the same for any count).
    #[arg(long)]
    threads: Option<usize>,
    /// Output HTML file (self-contained: figures embedded).
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    force: bool,
}

/// Runs `genu report`.
pub(super) fn run(a: ReportArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let threads = super::args::threads(a.threads)?;
    let source = a.model.source()?;
    let resolved = a.plan.resolve(&source)?;
    let compare = match &a.compare {
        None => None,
        Some(p) => {
            let plan = genu_core::planning::Plan::load(p)?;
            plan.check_model(&source.model(&Default::default())?)?;
            Some((plan.configuration(), p.display().to_string()))
        }
    };
    let t = Instant::now();
    let html = crate::report::build(
        &crate::report::Input {
            source: &source,
            configuration: &resolved.configuration,
            plan: resolved
                .plan
                .as_ref()
                .zip(a.plan.plan.as_ref().map(|p| p.display().to_string())),
            threads,
            compare: compare.as_ref().map(|(c, n)| (c, n.clone())),
        },
        &|what| eprintln!("report: {what} …"),
    )?;
    write_atomic(&a.out, html.as_bytes())?;
    eprintln!(
        "wrote {} ({} kB, {:.1} s)",
        a.out.display(),
        html.len() / 1024,
        t.elapsed().as_secs_f64()
    );
    Ok(())
}
