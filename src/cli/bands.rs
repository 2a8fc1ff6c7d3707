//! `genu bands`: the seeded Monte Carlo over the soft tissue's uncertain parameters — the 5th,
//! 50th and 95th percentiles of the compartment forces, their difference and each bundle's
//! force over the flexion, and each criterion's probability — into a CSV and its sidecar;
//! `--tornado` adds the one-at-a-time sensitivity.

use super::args::{ModelArg, PlanArgs};
use crate::output::{check_writable, sidecar, write_with_sidecar};
use anyhow::{bail, Result};
use clap::Args;
use genu_core::planning::bands;
use genu_core::planning::sensitivity::tornado;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct BandsArgs {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    plan: PlanArgs,
    /// Samples (1…100000; default: the plan's, else 500).
    #[arg(long)]
    samples: Option<usize>,
    /// Random seed (default: the plan's, else 1): the same seed, the same bands, for any
    /// --threads.
    #[arg(long)]
    seed: Option<u64>,
    /// Zero-load length spread (± %, the 95 % range of a normal; default: the plan's, else 5).
    #[arg(long)]
    l0_spread: Option<f64>,
    /// Stiffness spread (± %, 95 % range; default: the plan's, else 10).
    #[arg(long)]
    stiffness_spread: Option<f64>,
    /// Attachment spread (± mm a coordinate, 95 % range; default: the plan's, else 2).
    #[arg(long)]
    attachment_spread: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Also write the tornado (one-at-a-time sensitivity of the medial–lateral difference's
    /// RMS) to this CSV: `factor, low_N, high_N, effect_N`, largest effect first.
    #[arg(long)]
    tornado: Option<PathBuf>,
    /// Output CSV: `driver_deg`, then per quantity `<q>_nominal, <q>_p5, <q>_p50, <q>_p95`
    /// (N; quantities: the compartments' contact forces, `ml_difference_N` = medial −
    /// lateral, each bundle's force); the sidecar holds the spreads, the seed and each
    /// criterion's probability.
    #[arg(long)]
    out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

/// Runs `genu bands`.
pub(super) fn run(a: BandsArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    if let Some(t) = &a.tornado {
        check_writable(t, a.force)?;
        check_writable(&sidecar(t), a.force)?;
    }
    let threads = super::args::threads(a.threads)?;
    let source = a.model.source()?;
    let resolved = a.plan.resolve(&source)?;
    let mut spreads = resolved
        .plan
        .as_ref()
        .map(|p| p.uncertainty)
        .unwrap_or_default();
    if let Some(n) = a.samples {
        spreads.samples = n;
    }
    if let Some(s) = a.seed {
        spreads.seed = s;
    }
    if let Some(v) = a.l0_spread {
        spreads.l0_pct = v;
    }
    if let Some(v) = a.stiffness_spread {
        spreads.stiffness_pct = v;
    }
    if let Some(v) = a.attachment_spread {
        spreads.attachment_mm = v;
    }
    if let Err((field, why)) = spreads.check() {
        let flag = match field {
            "l0_pct" => "--l0-spread",
            "stiffness_pct" => "--stiffness-spread",
            "attachment_mm" => "--attachment-spread",
            _ => "--samples",
        };
        bail!("{flag}: {why}");
    }
    let configuration = &resolved.configuration;
    let model = configuration.build(&source.text, &source.name, &source.base)?;
    let t = Instant::now();
    let progress = Progress {
        tty: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        started: t,
    };
    let b = bands::run(
        &source.text,
        &source.name,
        &source.base,
        configuration,
        &spreads,
        threads,
        &progress,
    )?;
    if progress.tty {
        eprintln!();
    }
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let probabilities: serde_json::Map<String, serde_json::Value> = b
        .probabilities
        .iter()
        .map(|(n, p)| (n.clone(), serde_json::json!(p)))
        .collect();
    let meta = serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": crate::metadata::model_card(&model),
        "scenario": {
            "kind": "uncertainty bands (Monte Carlo, quasi-static passive flexion per sample)",
            "spreads": {
                "l0_pct": spreads.l0_pct, "stiffness_pct": spreads.stiffness_pct,
                "attachment_mm": spreads.attachment_mm,
                "meaning": "± the 95 % range of a normal distribution (σ = spread / 2), each bundle's zero-load length and stiffness and each attachment coordinate independently",
            },
            "samples": spreads.samples, "seed": spreads.seed,
            "rng": "ChaCha8, sample k on stream k of the seed (the same bands for any thread count)",
            "percentiles": "5, 50, 95 (linear between order statistics, Hyndman–Fan type 7)",
        },
        "variation": configuration.levers,
        "releases_pct": configuration.releases_pct,
        "plan": a.plan.plan.as_ref().map(|p| p.display().to_string()),
        "probabilities": probabilities,
        "failed_samples": b.failed,
        "run": { "threads": threads, "wall_ms": ms.round() },
    });
    let tornado_out = match &a.tornado {
        None => None,
        Some(path) => {
            let tt = tornado(
                &source.text,
                &source.name,
                &source.base,
                configuration,
                &spreads,
                threads,
            )?;
            let mut csv = String::from("factor,low_N,high_N,effect_N\n");
            for bar in &tt.bars {
                csv.push_str(&format!(
                    "{},{},{},{}\n",
                    bar.factor, bar.low_n, bar.high_n, bar.effect_n
                ));
            }
            Some((path, csv, tt.nominal_n))
        }
    };
    write_with_sidecar(&a.out, b.to_csv().as_bytes(), &meta)?;
    for (n, p) in &b.probabilities {
        eprintln!("P({n}) = {:.1} %", p * 100.0);
    }
    eprintln!(
        "wrote {} ({} samples, {} failed, seed {}, {threads} threads, {ms:.0} ms) and {}",
        a.out.display(),
        spreads.samples,
        b.failed,
        spreads.seed,
        meta_path.display()
    );
    if let Some((path, csv, nominal)) = tornado_out {
        let meta = serde_json::json!({
            "genu_version": env!("CARGO_PKG_VERSION"),
            "model": crate::metadata::model_card(&model),
            "scenario": {
                "kind": "one-at-a-time sensitivity of the medial–lateral contact force difference's RMS over the flexion",
                "levers": "each ± a third of its range about the plan",
                "bundles": "each bundle's zero-load length and stiffness ± the spreads",
                "effect": "the larger departure of low and high from the plan's own value",
            },
            "nominal_N": nominal,
            "variation": configuration.levers,
            "releases_pct": configuration.releases_pct,
        });
        write_with_sidecar(path, csv.as_bytes(), &meta)?;
        eprintln!(
            "wrote {} (plan's RMS difference {nominal:.1} N)",
            path.display()
        );
    }
    Ok(())
}

/// The samples' progress on stderr.
struct Progress {
    tty: bool,
    started: Instant,
}

impl bands::Progress for Progress {
    fn finished(&self, done: usize, total: usize) {
        super::sweep::progress_bar(
            done,
            total,
            self.started.elapsed().as_secs_f64(),
            self.tty,
            "samples",
        );
    }
}
