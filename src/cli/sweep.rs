//! `genu sweep`: many configurations (one at a time or full factorial), in parallel, into one
//! long CSV and its sidecar.

use super::args::{ModelArg, RunSolverArg};
use crate::metadata::metadata;
use crate::output::{check_writable, sidecar, sweep_csv, write_with_sidecar};
use anyhow::{anyhow, bail, Result};
use clap::Args;
use genu_core::model::Variation;
use genu_core::scenario::passive_flexion::{self, FlexionOptions, Solver};
use genu_core::scenario::variations::{self, Sweep, SweepObserver};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct SweepArgs {
    #[command(flatten)]
    pub(super) model: ModelArg,
    /// Varus/valgus tilts (deg, −6…6; positive = varus, medial side lower; negative = valgus):
    /// `start:stop:step` or a comma list, e.g. `-4:4:2` or `-2,0,2`.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) varus: Option<String>,
    /// Tibial slope changes (deg, −6…6; positive = more posterior, negative = anterior), as
    /// --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) slope: Option<String>,
    /// Insert thickness changes (mm, −3…3; positive = thicker), as --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) thickness: Option<String>,
    /// Tibial component rotations (deg, −10…10; positive = external, negative = internal),
    /// as --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) tibial_rotation: Option<String>,
    /// Femoral component rotations (deg, −6…6; positive = external, negative = internal), as
    /// --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) femoral_rotation: Option<String>,
    /// Femoral component flexions (deg, −5…5; positive = flexed, negative = extended), as
    /// --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) femoral_flexion: Option<String>,
    /// Distal femoral resection changes (mm, −3…3; positive = more bone resected: the joint
    /// line proximal), as --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) distal_resection: Option<String>,
    /// Posterior femoral resection changes (mm, −3…3; positive = more bone resected: the
    /// component anterior), as --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) posterior_resection: Option<String>,
    /// Implant size changes (whole steps in the model's size catalogue), as --varus.
    #[arg(long, allow_hyphen_values = true)]
    pub(super) implant_size: Option<String>,
    /// A plan file: every configuration is the plan's with the design's values added to its
    /// levers (a sweep about the plan), its releases carried; the CSV's lever columns are the
    /// configurations' own values.
    #[arg(long)]
    pub(super) plan: Option<PathBuf>,
    /// Vary one parameter at a time from the baseline (the default).
    #[arg(long, conflicts_with = "full_factorial")]
    pub(super) one_at_a_time: bool,
    /// Every combination of the given values.
    #[arg(long)]
    pub(super) full_factorial: bool,
    /// Solver.
    #[arg(long, value_enum, default_value = "quasi-static")]
    pub(super) solver: RunSolverArg,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub(super) threads: Option<usize>,
    /// Output CSV (long format; configuration and status columns first).
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    pub(super) force: bool,
}

/// Parses `start:stop:step` or a comma list.
fn parse_values(s: &str, what: &str) -> Result<Vec<f64>> {
    let bad = || {
        anyhow!(
            "--{what} '{s}': expected start:stop:step (e.g. -4:4:2) or a comma list (e.g. -2,0,2)"
        )
    };
    let number = |x: &str| {
        x.trim()
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(bad)
    };
    if s.contains(':') {
        let p: Vec<f64> = s.split(':').map(number).collect::<Result<_>>()?;
        if p.len() != 3 {
            return Err(bad());
        }
        if p[2] <= 0.0 {
            bail!("--{what} '{s}': expected start:stop:step with a positive step (e.g. -4:4:2), got a step of {}", p[2]);
        }
        if p[1] < p[0] {
            bail!("--{what} '{s}': expected start:stop:step with the stop at or above the start (e.g. -4:4:2), got {} below {}", p[1], p[0]);
        }
        let n = ((p[1] - p[0]) / p[2] + 1e-9).floor() as usize;
        if n > 10_000 {
            bail!("--{what} '{s}' gives {n} values; at most 10000");
        }
        Ok((0..=n).map(|k| p[0] + k as f64 * p[2]).collect())
    } else {
        s.split(',').map(number).collect()
    }
}

/// The most worker threads a sweep starts (each holds a model; beyond the cores they gain
/// nothing).
pub(super) const MAX_THREADS: usize = 256;

/// The sweep's progress on stderr (see [`progress_bar`]).
struct Progress {
    started: Instant,
    /// Whether stderr is a terminal (the bar is redrawn in place).
    tty: bool,
}

impl SweepObserver for Progress {
    fn finished(&self, done: usize, total: usize) {
        progress_bar(
            done,
            total,
            self.started.elapsed().as_secs_f64(),
            self.tty,
            "configurations",
        );
    }
    fn cancelled(&self) -> bool {
        super::injected_fault();
        false
    }
}

/// Runs `genu sweep`.
pub(super) fn run(a: SweepArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let given = [
        &a.varus,
        &a.slope,
        &a.thickness,
        &a.tibial_rotation,
        &a.femoral_rotation,
        &a.femoral_flexion,
        &a.distal_resection,
        &a.posterior_resection,
        &a.implant_size,
    ];
    let mut values = Vec::new();
    for (lever, flag) in Variation::LEVERS.iter().zip(given) {
        if let Some(text) = flag {
            values.push((lever, parse_values(text, lever.name)?));
        }
    }
    if values.is_empty() {
        bail!(
            "give at least one of {}",
            Variation::LEVERS
                .iter()
                .map(|l| format!("--{}", l.name))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let axes: Vec<variations::Axis> = values.iter().map(|(l, v)| (*l, v.as_slice())).collect();
    let configs = if a.full_factorial {
        variations::full_factorial(&axes)?
    } else {
        variations::one_at_a_time(&axes)?
    };
    let source = a.model.source()?;
    // about a plan: its levers added to each configuration's, its releases carried
    let plan = match &a.plan {
        None => None,
        Some(p) => {
            let plan = genu_core::planning::Plan::load(p)?;
            plan.check_model(&source.model(&Default::default())?)?;
            Some(plan)
        }
    };
    let configs: Vec<Variation> = match &plan {
        None => configs,
        Some(p) => configs
            .iter()
            .map(|c| {
                let mut v = p.levers;
                for l in &Variation::LEVERS {
                    let x = l.get(&v) + l.get(c);
                    l.set(&mut v, x);
                }
                v
            })
            .collect(),
    };
    let releases = plan
        .as_ref()
        .map(|p| p.releases_pct.clone())
        .unwrap_or_default();
    for c in &configs {
        c.validate()?;
    }
    // validate the model once, up front
    let probe = source.model(&Default::default())?;
    let opts = FlexionOptions::from_model(&probe, a.solver.first());
    // where the quasi-static solver fails (`--solver auto`), the dynamic one stands in
    let standin = (a.solver == RunSolverArg::Auto)
        .then(|| FlexionOptions::from_model(&probe, Solver::Dynamic));
    let threads = super::args::threads(a.threads)?;
    let t = Instant::now();
    let progress = Progress {
        started: t,
        // the progress bar redraws in place only on a terminal
        tty: std::io::IsTerminal::is_terminal(&std::io::stderr()),
    };
    let sweep = Sweep {
        text: &source.text,
        name: &source.name,
        base: &source.base,
        configurations: &configs,
        first: opts,
        standin,
        threads,
        releases_pct: &releases,
    };
    let outcomes = sweep.run(&progress);
    if progress.tty {
        eprintln!();
    }
    // the configurations the dynamic solver stood in for (`--solver auto`), and why
    let mut dynamic = Vec::new();
    for o in &outcomes {
        let c = o.variation;
        let failure = match &o.flexion {
            Ok(f) => f.error.as_ref(),
            Err(e) => Some(e),
        };
        match (
            failure,
            o.flexion
                .as_ref()
                .ok()
                .and_then(|f| f.first_failure.as_ref()),
        ) {
            (None, Some(why)) => {
                eprintln!(
                    "genu: configuration {}: the dynamic solver stood in ({why})",
                    c.describe()
                );
                dynamic.push(
                    serde_json::json!({ "variation": c, "quasi_static_failure": why.to_string() }),
                );
            }
            (Some(e), _) => eprintln!("genu: configuration {} failed: {e}", c.describe()),
            (None, None) => {}
        }
    }
    // one long CSV: configuration and status first
    let (csv, failures) = sweep_csv(&passive_flexion::columns(&probe), &outcomes);
    let total = configs.len();
    let mut run = serde_json::json!({
        "design": if a.full_factorial { "full-factorial" } else { "one-at-a-time" },
        "configurations": configs, "threads": threads, "failed": failures,
        "plan": a.plan.as_ref().map(|p| p.display().to_string()), "releases_pct": releases,
    });
    if a.solver == RunSolverArg::Auto {
        run["solver_requested"] = "auto".into();
        run["dynamic_for"] = dynamic.into();
    }
    let meta = metadata(&probe, &opts, run);
    write_with_sidecar(&a.out, csv.as_bytes(), &meta)?;
    eprintln!(
        "wrote {} ({} configurations, {failures} failed, {:.1} s) and {}",
        a.out.display(),
        total,
        t.elapsed().as_secs_f64(),
        meta_path.display()
    );
    if failures > 0 {
        let hint = if a.solver == RunSolverArg::QuasiStatic {
            "; --solver auto lets the dynamic solver stand in where the quasi-static one fails"
        } else {
            ""
        };
        bail!("{failures} of {total} configurations failed (marked in the status column){hint}");
    }
    Ok(())
}

/// A sweep's progress on stderr: a bar redrawn in place on a terminal (`tty`); into a file
/// or a pipe (a log) a line at every tenth of the configurations instead of one redraw per
/// configuration.
pub(super) fn progress_bar(done: usize, total: usize, secs: f64, tty: bool, what: &str) {
    if tty {
        // padded: a shorter line overwrites the end of a longer one
        eprint!("\r{:<72}", progress_line(done, total, secs, what));
    } else if done * 10 / total.max(1) != (done - 1) * 10 / total.max(1) || done == total {
        eprintln!("{}", progress_line(done, total, secs, what));
    }
}

/// A sweep's progress after `done` of `total` configurations (`what`) in `secs` seconds: the bar, the
/// count, the time so far and, until the last, the time left at the pace so far.
fn progress_line(done: usize, total: usize, secs: f64, what: &str) -> String {
    let width = 30;
    let filled = (done * width / total.max(1)).min(width);
    let mut line = format!(
        "[{}{}] {done}/{total} {what}, {secs:.1} s",
        "#".repeat(filled),
        " ".repeat(width - filled)
    );
    if done > 0 && done < total {
        let left = secs / done as f64 * (total - done) as f64;
        // tenths only while they matter
        let digits = if left < 10.0 { 1 } else { 0 };
        line.push_str(&format!(", about {left:.digits$} s left"));
    }
    line
}

#[cfg(test)]
mod tests {
    use super::progress_line;

    /// The time left is the time so far per configuration times those still to run; the bar
    /// fills in proportion; no estimate before the first or after the last.
    #[test]
    fn progress_estimates_the_time_left_at_the_pace_so_far() {
        assert_eq!(
            progress_line(5, 20, 2.0, "configurations"),
            format!(
                "[{}{}] 5/20 configurations, 2.0 s, about 6.0 s left",
                "#".repeat(7),
                " ".repeat(23)
            )
        );
        assert!(progress_line(10, 20, 42.0, "configurations").ends_with(", about 42 s left"));
        assert!(!progress_line(0, 20, 0.0, "configurations").contains("left"));
        assert_eq!(
            progress_line(20, 20, 8.04, "configurations"),
            format!("[{}] 20/20 configurations, 8.0 s", "#".repeat(30))
        );
    }
}
