//! `genu tune-pid`: the squat controller's gains by the thesis's rules (§2.4), found by
//! closed-loop runs of the model itself, written as a tuned copy of the model file.

use super::squat::{squat_source, Design};
use crate::output::{check_writable, sidecar, write_with_sidecar};
use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use genu_core::model::Model;
use genu_core::scenario::pid_tuning::{tune, Rule};
use std::path::PathBuf;
use std::time::Instant;

/// The tuning rule.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum RuleArg {
    /// The thesis's rule for models with tendons: the smallest K_p whose squat keeps the hip
    /// within --percent of its travel from the setpoint, K_d = K_p · 10⁻³ s, K_i = 5 N/(mm·s).
    Tendon,
    /// Continuous cycling: the hip held for --hold-s with K_i = K_d = 0, the smallest K_p
    /// oscillating steadily is K_U (period P_U); then K_p = 0.2 K_U, K_i = 0.4 K_U / P_U,
    /// K_d = 0.2 K_U · P_U / 3 ("no overshoot"). Refused, with the ratios measured, on a loop
    /// damped at every gain.
    ZieglerNichols,
}

#[derive(Args, Debug)]
pub(super) struct TunePidArgs {
    /// The built-in squat model's insert (ignored with --model).
    #[arg(long, value_enum, default_value = "uc")]
    design: Design,
    /// A squat model file (TOML with `[scenario] kind = "squat"`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// The rule.
    #[arg(long, value_enum, default_value = "tendon")]
    rule: RuleArg,
    /// Tendon rule: the bound on the largest setpoint error (% of the hip's travel).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    percent: f64,
    /// Ziegler–Nichols: how long each run holds the hip (s).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    hold_s: f64,
    /// Where to write the tuned model file (the model with the gains set in place and a first
    /// line saying how); a `<out>.json` sidecar lists every run (K_p, K_i, K_d, the measure).
    #[arg(long)]
    out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

/// Runs `genu tune-pid`.
pub(super) fn run(a: TunePidArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let source = squat_source(a.design, a.model.as_deref())?;
    let rule = match a.rule {
        RuleArg::Tendon => Rule::Tendon {
            percent_of_travel: a.percent,
        },
        RuleArg::ZieglerNichols => Rule::ZieglerNichols { hold_s: a.hold_s },
    };
    let (rule_name, measure) = match a.rule {
        RuleArg::Tendon => ("tendon", "error_percent_of_travel"),
        RuleArg::ZieglerNichols => ("ziegler-nichols", "amplitude_ratio"),
    };
    eprintln!(
        "genu tune-pid: {} — the {rule_name} rule, each run a closed-loop squat{}",
        source.name,
        match rule {
            Rule::Tendon { percent_of_travel } =>
                format!(" to 90° (bound: {percent_of_travel} % of the hip's travel)"),
            Rule::ZieglerNichols { hold_s } => format!(" holding the hip for {hold_s} s"),
        }
    );
    let t = Instant::now();
    let tuning = tune(
        &source.text,
        &source.name,
        &source.base,
        rule,
        None,
        &|i, kp| eprintln!("  run {}: K_p {kp:.2} N/mm …", i + 1),
    )?;
    let secs = t.elapsed().as_secs_f64();
    println!("run     K_p_N_per_mm   K_i_N_per_mm_s   K_d_N_s_per_mm   {measure:>24}   holds");
    for (i, x) in tuning.trials.iter().enumerate() {
        println!(
            "{:<7} {:>13.3} {:>16.3} {:>16.4} {:>26.4}   {}",
            i + 1,
            x.gains.kp_n_per_mm,
            x.gains.ki_n_per_mm_s,
            x.gains.kd_n_s_per_mm,
            x.measure,
            if x.holds { "yes" } else { "no" }
        );
    }
    let how = match rule {
        Rule::Tendon { percent_of_travel } => {
            format!("genu tune-pid --rule tendon --percent {percent_of_travel}")
        }
        Rule::ZieglerNichols { hold_s } => {
            format!("genu tune-pid --rule ziegler-nichols --hold-s {hold_s}")
        }
    };
    let tuned = tuning.tuned_text(&source.text, &source.name, &how)?;
    // the tuned file must load as it is
    let m = Model::from_str(&tuned, &a.out.display().to_string(), &source.base)
        .context("the tuned model does not load")?;
    let g = tuning.gains;
    let meta = serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": { "name": m.name, "source": source.name, "fnv1a64_tuned": format!("{:016x}", m.source_hash) },
        "rule": rule_name,
        "controller": tuning.controller,
        "before": { "kp_n_per_mm": tuning.before.kp_n_per_mm, "ki_n_per_mm_s": tuning.before.ki_n_per_mm_s, "kd_n_s_per_mm": tuning.before.kd_n_s_per_mm },
        "gains": { "kp_n_per_mm": g.kp_n_per_mm, "ki_n_per_mm_s": g.ki_n_per_mm_s, "kd_n_s_per_mm": g.kd_n_s_per_mm },
        "ultimate": tuning.ultimate.map(|(ku, pu)| serde_json::json!({ "ku_n_per_mm": ku, "pu_s": pu })),
        "runs": tuning.trials.iter().map(|x| serde_json::json!({
            "kp_n_per_mm": x.gains.kp_n_per_mm, "ki_n_per_mm_s": x.gains.ki_n_per_mm_s,
            "kd_n_s_per_mm": x.gains.kd_n_s_per_mm, measure: x.measure, "holds": x.holds })).collect::<Vec<_>>(),
        "wall_s": secs,
    });
    write_with_sidecar(&a.out, tuned.as_bytes(), &meta)?;
    println!(
        "{} runs, {secs:.1} s: K_p {:.3} N/mm, K_i {:.3} N/(mm·s), K_d {:.4} N·s/mm (were {}, {}, {}); wrote {} and {}",
        tuning.trials.len(),
        g.kp_n_per_mm,
        g.ki_n_per_mm_s,
        g.kd_n_s_per_mm,
        tuning.before.kp_n_per_mm,
        tuning.before.ki_n_per_mm_s,
        tuning.before.kd_n_s_per_mm,
        a.out.display(),
        meta_path.display()
    );
    Ok(())
}
