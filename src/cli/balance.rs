//! `genu balance`: auto-balance — the plan, within the levers (and releases) allowed to move
//! and their ranges, that minimises the objective from the start plan; writes the proposed
//! plan file and prints the objective and the criteria before and after.

use super::args::{ModelArg, PlanArgs};
use crate::output::{check_writable, write_atomic};
use anyhow::{bail, Result};
use clap::Args;
use genu_core::planning::balance::{balance, describe_free, Free, Problem, Settings};
use genu_core::planning::Plan;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct BalanceArgs {
    #[command(flatten)]
    model: ModelArg,
    /// The start plan: the surgeon's current one (a plan file and/or the lever flags).
    #[command(flatten)]
    plan: PlanArgs,
    /// What may move, comma-separated: lever names (varus, slope, thickness,
    /// tibial-rotation, femoral-rotation, femoral-flexion, distal-resection,
    /// posterior-resection) or `release:<bundle>`, each with an optional range `=lo:hi` in its
    /// unit (default: its whole range; a release's ±10 %), e.g.
    /// `varus,slope=-3:3,release:aMCL=-5:5`.
    #[arg(long, allow_hyphen_values = true)]
    free: String,
    /// Most objective evaluations (each one passive flexion), 10…10000.
    #[arg(long, default_value_t = 400)]
    max_evaluations: usize,
    /// Write the best plan found even when it does not meet every criterion (by default
    /// genu then says which criterion binds and writes nothing).
    #[arg(long)]
    allow_unmet: bool,
    /// Output plan file (TOML, docs/model-format.md "Plan files").
    #[arg(long)]
    out: PathBuf,
    /// Replace an existing file.
    #[arg(long)]
    force: bool,
}

/// Runs `genu balance`.
pub(super) fn run(a: BalanceArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    if !(10..=10_000).contains(&a.max_evaluations) {
        bail!(
            "--max-evaluations {}: expected 10 to 10000 flexions",
            a.max_evaluations
        );
    }
    let free = Free::parse_list(&a.free)?;
    let source = a.model.source()?;
    let resolved = a.plan.resolve(&source)?;
    let start = resolved.configuration;
    let weights = resolved
        .plan
        .as_ref()
        .map(|p| p.objective)
        .unwrap_or_default();
    let problem = Problem {
        text: &source.text,
        name: &source.name,
        base: &source.base,
        start: &start,
    };
    let t = Instant::now();
    let p = balance(
        &problem,
        &Settings {
            free: &free,
            weights,
            max_evaluations: a.max_evaluations,
        },
    )?;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let say = |what: &str, e: &genu_core::planning::balance::Evaluated| {
        eprintln!(
            "{what}: {} — objective {:.2} N (ML difference RMS {:.1} N, bundles over the limit {:.1} N, lift-off {:.2} N, movement {:.3})",
            describe_free(&free, &e.configuration),
            e.terms.total,
            e.terms.ml_rms_n,
            e.terms.over_limit_n,
            e.terms.liftoff_n,
            e.terms.movement
        );
        for v in &e.verdicts {
            eprintln!(
                "  {} {}: {}",
                if v.met { "meets" } else { "FAILS" },
                v.name,
                v.detail
            );
        }
    };
    say("start", &p.start);
    say("proposed", &p.proposed);
    eprintln!(
        "{} flexions in {ms:.0} ms{}",
        p.evaluations,
        if p.failed > 0 {
            format!(" ({} failed and were costed 10⁹ N)", p.failed)
        } else {
            String::new()
        }
    );
    let unmet = p.unmet();
    if !unmet.is_empty() && !a.allow_unmet {
        let binding: Vec<String> = unmet
            .iter()
            .map(|v| format!("{} ({})", v.name, v.detail))
            .collect();
        bail!(
            "no plan the optimiser found within the free levers' ranges ({}) meets every criterion: the best fails {}; widen the ranges, free more levers, or --allow-unmet to write it anyway (nothing written)",
            a.free,
            binding.join("; ")
        );
    }
    let model = source.model(&Default::default())?;
    let mut plan = Plan::new(
        &model,
        &p.proposed.configuration,
        &format!(
            "proposed by genu balance --free {} from {} (objective {:.2} N → {:.2} N)",
            a.free,
            start.describe(),
            p.start.terms.total,
            p.proposed.terms.total
        ),
    );
    // the start plan's objective and uncertainty settings go with the proposal
    if let Some(given) = &resolved.plan {
        plan.objective = given.objective;
        plan.uncertainty = given.uncertainty;
    }
    write_atomic(&a.out, plan.to_toml().as_bytes())?;
    eprintln!("wrote {}", a.out.display());
    Ok(())
}
