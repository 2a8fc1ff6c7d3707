//! Command line: `simulate`, `sweep`, `calibrate`, `app`, `render`, `plot`, `mesh`; without a
//! subcommand, the app on the built-in balanced TKA model (or, without a display, its passive
//! flexion with a summary).

use crate::output::{check_writable, sidecar, write_atomic};
use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};
use genu_core::geometry::implant::{femur_bone, tibia_bone, ImplantParams, Side};
use genu_core::geometry::mesh::TriMesh;
use genu_core::model::{Model, Variation};
use genu_core::scenario::calibration;
use genu_core::scenario::passive_flexion::{self, FlexionOptions, Solver};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The built-in, balanced TKA model.
pub const BUILTIN_MODEL: &str = include_str!("../assets/models/tka_balancing.toml");
/// Its name in messages.
pub const BUILTIN_NAME: &str = "<built-in tka_balancing.toml>";

/// genu — multibody simulation of prosthetic knees: TKA ligament balancing.
#[derive(Parser, Debug)]
#[command(version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Passive flexion of one configuration; one CSV row per degree of the driven angle.
    Simulate(SimulateArgs),
    /// Many configurations (one at a time or full factorial), in parallel, into one CSV.
    Sweep(SweepArgs),
    /// Tune the bundles' zero-load lengths (Guess & Razu) and write the tuned model.
    Calibrate(CalibrateArgs),
    /// Open the planning app on a model (what `genu` without a subcommand does with the
    /// built-in model).
    App {
        #[command(flatten)]
        model: ModelArg,
    },
    /// Render the whole app headless to PNG (no window, no display, no GPU needed).
    Render(RenderArgs),
    /// Draw the validation figures (thesis Figs. 29–34) as PNG, and their key numbers as CSV.
    Plot {
        #[command(flatten)]
        model: ModelArg,
        /// Output folder.
        #[arg(long, default_value = "docs/figures")]
        out: PathBuf,
    },
    /// Write the generated implant and bone meshes (OBJ, mm), byte-for-byte reproducible.
    Mesh {
        /// Output folder.
        #[arg(long, default_value = "assets/meshes")]
        out: PathBuf,
    },
}

#[derive(Copy, Clone, Debug, ValueEnum, PartialEq, Eq)]
enum SolverArg {
    /// Newton equilibrium at each angle (fast; the default).
    QuasiStatic,
    /// Implicit dynamics: 0.5 s settling, then the 10 s quintic drive.
    Dynamic,
}

/// The solver of a simulation or a sweep: either one, or the quasi-static one with the dynamic
/// one standing in where it fails.
#[derive(Copy, Clone, Debug, ValueEnum, PartialEq, Eq)]
enum RunSolverArg {
    /// Newton equilibrium at each angle (fast; the default).
    QuasiStatic,
    /// Implicit dynamics: 0.5 s settling, then the 10 s quintic drive.
    Dynamic,
    /// Quasi-static, and the dynamic solver for a configuration where it fails (does not
    /// converge, or its state becomes non-finite), as the app does; stderr and the sidecar name
    /// each such configuration and why.
    Auto,
}

impl RunSolverArg {
    /// The solver that runs first.
    fn first(self) -> Solver {
        match self {
            RunSolverArg::Dynamic => Solver::Dynamic,
            RunSolverArg::QuasiStatic | RunSolverArg::Auto => Solver::QuasiStatic,
        }
    }
}

#[derive(Args, Debug)]
struct ModelArg {
    /// Model file (TOML, docs/model-format.md). Default: the built-in balanced TKA model.
    #[arg(long)]
    model: Option<PathBuf>,
}

/// One implant variation, in the clinical convention.
#[derive(Args, Debug)]
struct VariationArgs {
    /// Varus/valgus tilt of the tibial component (deg, −6…6): positive = varus (medial side
    /// lower), negative = valgus.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    varus: f64,
    /// Tibial slope change (deg, −6…6): positive = more posterior slope, negative = anterior.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    slope: f64,
    /// Insert thickness change (mm, −3…3): positive = thicker.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    thickness: f64,
}

impl VariationArgs {
    fn variation(&self) -> Variation {
        Variation {
            varus_deg: self.varus,
            slope_deg: self.slope,
            thickness_mm: self.thickness,
        }
    }
}

#[derive(Args, Debug)]
struct SimulateArgs {
    #[command(flatten)]
    model: ModelArg,
    #[command(flatten)]
    variation: VariationArgs,
    /// Solver.
    #[arg(long, value_enum, default_value = "quasi-static")]
    solver: RunSolverArg,
    /// Output CSV (a `<out>.json` sidecar records version, model hash and settings).
    #[arg(long)]
    out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct SweepArgs {
    #[command(flatten)]
    model: ModelArg,
    /// Varus/valgus tilts (deg, −6…6; positive = varus, medial side lower; negative = valgus):
    /// `start:stop:step` or a comma list, e.g. `-4:4:2` or `-2,0,2`.
    #[arg(long, allow_hyphen_values = true)]
    varus: Option<String>,
    /// Tibial slope changes (deg, −6…6; positive = more posterior, negative = anterior), as
    /// --varus.
    #[arg(long, allow_hyphen_values = true)]
    slope: Option<String>,
    /// Insert thickness changes (mm, −3…3; positive = thicker), as --varus.
    #[arg(long, allow_hyphen_values = true)]
    thickness: Option<String>,
    /// Vary one parameter at a time from the baseline (the default).
    #[arg(long, conflicts_with = "full_factorial")]
    one_at_a_time: bool,
    /// Every combination of the given values.
    #[arg(long)]
    full_factorial: bool,
    /// Solver.
    #[arg(long, value_enum, default_value = "quasi-static")]
    solver: RunSolverArg,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Output CSV (long format; configuration and status columns first).
    #[arg(long)]
    out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct RenderArgs {
    #[command(flatten)]
    model: ModelArg,
    /// Output PNG.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    variation: VariationArgs,
    /// Image size in pixels, WxH.
    #[arg(long, default_value = "1280x800")]
    size: String,
    /// 3D view: `sagittal` (from the lateral side) or `coronal` (from the front).
    #[arg(long, default_value = "sagittal", value_parser = ["sagittal", "coronal"])]
    view: String,
    /// Driver angle (deg, 5…110) at which the 3D view poses the knee and the plots' cursor
    /// stands.
    #[arg(long, default_value_t = 45.0)]
    at: f64,
    /// Replace an existing file.
    #[arg(long)]
    force: bool,
}

#[derive(Args, Debug)]
struct CalibrateArgs {
    #[command(flatten)]
    model: ModelArg,
    /// Where to write the tuned model file.
    #[arg(long)]
    out: PathBuf,
    /// Start every bundle at this strain (1; e.g. 0.03 = 3 %) in the knee's settled pose at
    /// the first angle (5°), Guess & Razu's start, instead of at the file's zero-load lengths.
    /// The shipped model is `genu calibrate --reference-strain 0.03` of itself.
    #[arg(long, value_name = "STRAIN")]
    reference_strain: Option<f64>,
    /// Largest number of flexion runs.
    #[arg(long, default_value_t = 80)]
    max_iterations: usize,
    /// Solver of each flexion run (the dynamic one for a model whose quasi-static solve
    /// stalls; each run then takes seconds).
    #[arg(long, value_enum, default_value = "quasi-static")]
    solver: SolverArg,
    /// Replace an existing output file.
    #[arg(long)]
    force: bool,
}

/// Parses the command line and runs it.
pub fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Simulate(a)) => simulate(a),
        Some(Command::Sweep(a)) => sweep(a),
        Some(Command::Calibrate(a)) => calibrate_cmd(a),
        Some(Command::Mesh { out }) => write_meshes(&out),
        Some(Command::Render(a)) => render(a),
        Some(Command::App { model }) => run_app(app_source(&model)?),
        Some(Command::Plot { model, out }) => {
            let (text, name, base) = model_source(&model)?;
            crate::plot::validation_figures(&text, &name, &base, &out)
        }
        None => default_run(),
    }
}

/// The model's text, name and base folder.
fn model_source(arg: &ModelArg) -> Result<(String, String, PathBuf)> {
    match &arg.model {
        None => Ok((
            BUILTIN_MODEL.to_string(),
            BUILTIN_NAME.to_string(),
            PathBuf::from("."),
        )),
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read the model file {}", p.display()))?;
            Ok((
                text,
                p.display().to_string(),
                p.parent().map(Path::to_path_buf).unwrap_or_default(),
            ))
        }
    }
}

fn solver_of(s: SolverArg) -> Solver {
    match s {
        SolverArg::QuasiStatic => Solver::QuasiStatic,
        SolverArg::Dynamic => Solver::Dynamic,
    }
}

/// A run's error; a stalled quasi-static solve points to the dynamic solver, which converges
/// where it does not (rare corners of the range: a thick insert under a tilted tray, the tibia
/// on one contact at several hundred newtons; docs/validation.md). `what` the run was of;
/// `auto`: whether the command offers `--solver auto`.
fn to_dynamic(solver: Solver, e: genu_core::Error, what: &str, auto: bool) -> anyhow::Error {
    match solver {
        Solver::QuasiStatic if e.is_solver_failure() => {
            let or_auto = if auto {
                ", or --solver auto to run it only where the quasi-static one fails"
            } else {
                ""
            };
            anyhow!("{e}\n  (the dynamic solver may get through this {what}: --solver dynamic{or_auto})")
        }
        _ => anyhow::Error::from(e),
    }
}

fn solver_name(s: Solver) -> &'static str {
    match s {
        Solver::QuasiStatic => "quasi-static",
        Solver::Dynamic => "dynamic",
    }
}

/// Metadata written beside every CSV.
pub fn metadata(
    model: &Model,
    opts: &FlexionOptions,
    extra: serde_json::Value,
) -> serde_json::Value {
    serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": { "name": model.name, "source": model.source, "fnv1a64": format!("{:016x}", model.source_hash) },
        "scenario": { "kind": "passive_flexion", "start_deg": opts.start_deg, "end_deg": opts.end_deg, "step_deg": opts.step_deg },
        "solver": {
            "kind": solver_name(opts.solver),
            "quasi_static": { "tol_force_N": opts.static_options.tol_force_n, "tol_torque_Nm": opts.static_options.tol_torque_nm,
                "max_iterations": opts.static_options.max_iterations, "max_step_mm": opts.static_options.max_step_m * 1e3,
                "max_step_deg": opts.static_options.max_step_rad.to_degrees(), "viscous_damping": false },
            "dynamic": { "atol_mm": opts.dynamic_options.atol_m * 1e3, "atol_deg": opts.dynamic_options.atol_rad.to_degrees(),
                "h_max_s": opts.dynamic_options.h_max, "scheme": "BDF2, variable step" },
        },
        "liftoff_N": opts.liftoff_n,
        "run": extra,
    })
}

fn simulate(a: SimulateArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let (text, name, base) = model_source(&a.model)?;
    let variation = a.variation.variation();
    let model = Model::from_str_with(&text, &name, &base, &variation)?;
    let first = FlexionOptions::from_model(&model, a.solver.first());
    // where the quasi-static solver fails (`--solver auto`), the dynamic one stands in
    let standin = (a.solver == RunSolverArg::Auto)
        .then(|| FlexionOptions::from_model(&model, Solver::Dynamic));
    let t = Instant::now();
    let say = |_: &FlexionOptions, failure: Option<&genu_core::Error>| {
        if let Some(e) = failure {
            eprintln!("genu: {e}\n  the dynamic solver stands in (--solver auto)");
        }
    };
    let attempt =
        passive_flexion::run_with_standin(&model, &first, standin.as_ref(), &|| false, &say);
    let opts = attempt.opts;
    let fallback = attempt.first_failure.map(|e| e.to_string());
    if let Some(e) = attempt.partial.error {
        return Err(to_dynamic(opts.solver, e, "configuration", true));
    }
    let record = attempt.partial.record;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    write_atomic(&a.out, record.to_csv().as_bytes())?;
    let mut run = serde_json::json!({ "variation": variation });
    if a.solver == RunSolverArg::Auto {
        run["solver_requested"] = "auto".into();
        run["quasi_static_failure"] = fallback.into();
    }
    let meta = metadata(&model, &opts, run);
    write_atomic(&meta_path, serde_json::to_string_pretty(&meta)?.as_bytes())?;
    eprintln!(
        "wrote {} ({} rows; {} solver, {ms:.0} ms) and {}",
        a.out.display(),
        record.rows.len(),
        solver_name(opts.solver),
        meta_path.display()
    );
    Ok(())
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

fn sweep(a: SweepArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let vals = |o: &Option<String>, w: &str| o.as_deref().map(|s| parse_values(s, w)).transpose();
    let (vv, vs, vt) = (
        vals(&a.varus, "varus")?,
        vals(&a.slope, "slope")?,
        vals(&a.thickness, "thickness")?,
    );
    if vv.is_none() && vs.is_none() && vt.is_none() {
        bail!("give at least one of --varus, --slope, --thickness");
    }
    let mut configs: Vec<Variation> = Vec::new();
    if a.full_factorial {
        for &v in vv.as_deref().unwrap_or(&[0.0]) {
            for &s in vs.as_deref().unwrap_or(&[0.0]) {
                for &t in vt.as_deref().unwrap_or(&[0.0]) {
                    configs.push(Variation {
                        varus_deg: v,
                        slope_deg: s,
                        thickness_mm: t,
                    });
                }
            }
        }
    } else {
        configs.push(Variation::default());
        for &v in vv.as_deref().unwrap_or(&[]) {
            configs.push(Variation {
                varus_deg: v,
                ..Default::default()
            });
        }
        for &s in vs.as_deref().unwrap_or(&[]) {
            configs.push(Variation {
                slope_deg: s,
                ..Default::default()
            });
        }
        for &t in vt.as_deref().unwrap_or(&[]) {
            configs.push(Variation {
                thickness_mm: t,
                ..Default::default()
            });
        }
        let mut seen = Vec::new();
        configs.retain(|c| {
            let key = (
                c.varus_deg.to_bits(),
                c.slope_deg.to_bits(),
                c.thickness_mm.to_bits(),
            );
            if seen.contains(&key) {
                false
            } else {
                seen.push(key);
                true
            }
        });
    }
    for c in &configs {
        c.validate()?;
    }
    let (text, name, base) = model_source(&a.model)?;
    // validate the model once, up front
    let probe = Model::from_str(&text, &name, &base)?;
    let opts = FlexionOptions::from_model(&probe, a.solver.first());
    // where the quasi-static solver fails (`--solver auto`), the dynamic one stands in
    let standin = (a.solver == RunSolverArg::Auto)
        .then(|| FlexionOptions::from_model(&probe, Solver::Dynamic));
    let threads = a
        .threads
        .unwrap_or_else(|| {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        })
        .max(1);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    // per configuration: its block of the long CSV (written in the workers) and, where the
    // dynamic solver stood in, why the quasi-static one did not do
    type Slot = std::sync::Mutex<Option<(crate::output::Block, Option<String>)>>;
    let results: Vec<Slot> = configs
        .iter()
        .map(|_| std::sync::Mutex::new(None))
        .collect();
    let t = Instant::now();
    let total = configs.len();
    // the progress bar redraws in place only on a terminal
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    std::thread::scope(|s| {
        for _ in 0..threads.min(total) {
            s.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= total {
                    break;
                }
                let c = &configs[i];
                let r = match Model::from_str_with(&text, &name, &base, c) {
                    Err(e) => ((*c, Err((String::new(), e.to_string()))), None),
                    Ok(m) => {
                        let attempt = passive_flexion::run_with_standin(
                            &m,
                            &opts,
                            standin.as_ref(),
                            &|| false,
                            &|_, _| {},
                        );
                        let (p, why) = (
                            attempt.partial,
                            attempt.first_failure.map(|e| e.to_string()),
                        );
                        let lines = match p.error {
                            None => Ok(crate::output::long_csv_block(c, &p.record)),
                            Some(e) => {
                                let reason = e.to_string();
                                Err((
                                    crate::output::long_csv_failed_block(
                                        c,
                                        &p.record,
                                        p.failed_at_deg,
                                        &reason,
                                    ),
                                    reason,
                                ))
                            }
                        };
                        ((*c, lines), why)
                    }
                };
                if let Ok(mut slot) = results[i].lock() {
                    *slot = Some(r);
                }
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                progress_bar(d, total, t.elapsed().as_secs_f64(), tty);
            });
        }
    });
    if tty {
        eprintln!();
    }
    // one long CSV: configuration and status first
    let columns = passive_flexion::columns(&probe);
    let mut blocks = Vec::with_capacity(total);
    // the configurations the dynamic solver stood in for (`--solver auto`), and why
    let mut dynamic = Vec::new();
    for (c, slot) in configs.iter().zip(&results) {
        let (block, why) = slot
            .lock()
            .ok()
            .and_then(|mut g| g.take())
            .unwrap_or_else(|| ((*c, Err((String::new(), "not run".into()))), None));
        match (&block.1, why) {
            (Ok(_), Some(why)) => {
                eprintln!("genu: configuration varus {} slope {} thickness {}: the dynamic solver stood in ({why})", c.varus_deg, c.slope_deg, c.thickness_mm);
                dynamic.push(serde_json::json!({ "variation": c, "quasi_static_failure": why }));
            }
            (Err((_, e)), _) => eprintln!(
                "genu: configuration varus {} slope {} thickness {} failed: {e}",
                c.varus_deg, c.slope_deg, c.thickness_mm
            ),
            (Ok(_), None) => {}
        }
        blocks.push(block);
    }
    let (csv, failures) = crate::output::long_csv_of_blocks(&columns, &blocks);
    write_atomic(&a.out, csv.as_bytes())?;
    let mut run = serde_json::json!({
        "design": if a.full_factorial { "full-factorial" } else { "one-at-a-time" },
        "configurations": configs, "threads": threads, "failed": failures,
    });
    if a.solver == RunSolverArg::Auto {
        run["solver_requested"] = "auto".into();
        run["dynamic_for"] = dynamic.into();
    }
    let meta = metadata(&probe, &opts, run);
    write_atomic(&meta_path, serde_json::to_string_pretty(&meta)?.as_bytes())?;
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
fn progress_bar(done: usize, total: usize, secs: f64, tty: bool) {
    if tty {
        // padded: a shorter line overwrites the end of a longer one
        eprint!("\r{:<72}", progress_line(done, total, secs));
    } else if done * 10 / total.max(1) != (done - 1) * 10 / total.max(1) || done == total {
        eprintln!("{}", progress_line(done, total, secs));
    }
}

/// A sweep's progress after `done` of `total` configurations in `secs` seconds: the bar, the
/// count, the time so far and, until the last, the time left at the pace so far.
fn progress_line(done: usize, total: usize, secs: f64) -> String {
    let width = 30;
    let filled = (done * width / total.max(1)).min(width);
    let mut line = format!(
        "[{}{}] {done}/{total} configurations, {secs:.1} s",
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

fn calibrate_cmd(a: CalibrateArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let (text, name, base) = model_source(&a.model)?;
    let mut model = Model::from_str(&text, &name, &base)?;
    let opts = FlexionOptions::from_model(&model, solver_of(a.solver));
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
    let cal = calibration::calibrate(&mut model, &opts, a.max_iterations, |it, forces| {
        let s: Vec<String> = forces.iter().map(|(n, f)| format!("{n} {f:.1}")).collect();
        eprintln!("iteration {it}: largest forces (N): {}", s.join(", "));
    })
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
    Model::from_str(&tuned, &a.out.display().to_string(), &base)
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

fn default_run() -> Result<()> {
    let has_display =
        std::env::var_os("DISPLAY").is_some() || std::env::var_os("WAYLAND_DISPLAY").is_some();
    if has_display {
        return run_app(crate::runner::Source::builtin());
    }
    eprintln!("genu: no display (DISPLAY is not set): printing the built-in model's passive flexion instead of opening the app.");
    eprintln!("genu {}: passive flexion of the built-in balanced TKA model (`genu render --out app.png` draws the app without a display; see `genu --help`).", env!("CARGO_PKG_VERSION"));
    let model = Model::from_str(BUILTIN_MODEL, BUILTIN_NAME, Path::new("."))?;
    let opts = FlexionOptions::from_model(&model, Solver::QuasiStatic);
    let t = Instant::now();
    let rec = passive_flexion::run(&model, &opts)?;
    let cols = [
        "flexion_deg",
        "aMCL_force_N",
        "iMCL_force_N",
        "pMCL_force_N",
        "aLCL_force_N",
        "sLCL_force_N",
        "pLCL_force_N",
        "medial_contact_N",
        "lateral_contact_N",
        "total_contact_N",
    ];
    println!(
        "{}",
        ["driver_deg"]
            .iter()
            .chain(cols.iter())
            .copied()
            .collect::<Vec<_>>()
            .join("  ")
    );
    for r in rec.rows.iter().step_by(15) {
        let mut line = format!("{:>10.0}", r[0].unwrap_or(f64::NAN));
        for c in cols {
            line.push_str(&format!(
                "  {:>w$.1}",
                r[rec.index(c).unwrap_or(0)].unwrap_or(0.0),
                w = c.len()
            ));
        }
        println!("{line}");
    }
    println!(
        "{} angles in {:.0} ms",
        rec.rows.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
    Ok(())
}

/// Renders the app offscreen (egui_kittest on wgpu; Mesa's software renderer will do).
fn render(a: RenderArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let variation = a.variation.variation();
    variation.validate()?;
    let (w, h) = a
        .size
        .split_once('x')
        .and_then(|(w, h)| Some((w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?)))
        .filter(|&(w, h)| (200..=8192).contains(&w) && (200..=8192).contains(&h))
        .ok_or_else(|| {
            anyhow!(
                "--size '{}': expected WxH in pixels, each 200…8192, e.g. 1280x800",
                a.size
            )
        })?;
    if !(5.0..=110.0).contains(&a.at) {
        return Err(anyhow!(
            "--at {}: expected a driver angle within 5…110°",
            a.at
        ));
    }
    let view = crate::view3d::ViewPreset::parse(&a.view)
        .ok_or_else(|| anyhow!("--view '{}': expected sagittal or coronal", a.view))?;
    let source = std::sync::Arc::new(app_source(&a.model)?);
    let _runtime = RuntimeDir::ensure();
    let mut harness = egui_kittest::Harness::builder()
        .with_size(egui::vec2(w as f32, h as f32))
        .with_theme(egui::Theme::Light)
        .wgpu()
        .build_eframe(|cc| crate::app::GenuApp::new(source, &cc.egui_ctx, true));
    harness.state_mut().set_view(view);
    harness.state_mut().set_cursor(a.at);
    harness.run();
    if !variation.is_neutral() {
        harness.state_mut().set_variation(variation);
        harness.run();
    }
    let image = harness
        .render()
        .map_err(|e| anyhow!("offscreen rendering failed: {e}"))?;
    let configuration = harness
        .state()
        .current()
        .map(|s| crate::app::configuration(&s.request))
        .unwrap_or_default();
    let text = crate::output::png_text(&format!(
        "{configuration} · {} view at {:.0}°",
        a.view, a.at
    ));
    let png = crate::output::png_with_text(image.as_raw(), image.width(), image.height(), &text)?;
    write_atomic(&a.out, &png)?;
    eprintln!("wrote {} ({w}×{h})", a.out.display());
    Ok(())
}

/// A private runtime directory for an offscreen render where the environment names none.
/// Vulkan's device-selection layer asks for a Wayland display, and without `XDG_RUNTIME_DIR`
/// the Wayland client prints "error: XDG_RUNTIME_DIR is invalid or not set in the
/// environment." on a render that is fine (a CI machine, a shell without a login session).
/// The directory (0700, under the temporary directory) is removed when this is dropped.
struct RuntimeDir(Option<PathBuf>);

impl RuntimeDir {
    fn ensure() -> RuntimeDir {
        let given = std::env::var_os("XDG_RUNTIME_DIR").map(PathBuf::from);
        if given.is_some_and(|d| d.is_absolute() && d.is_dir()) {
            return RuntimeDir(None);
        }
        let dir = std::env::temp_dir().join(format!("genu-runtime-{}", std::process::id()));
        let mut builder = std::fs::DirBuilder::new();
        #[cfg(unix)]
        std::os::unix::fs::DirBuilderExt::mode(&mut builder, 0o700);
        if builder.create(&dir).is_err() {
            return RuntimeDir(None);
        }
        // before the renderer starts: no other thread reads the environment yet
        std::env::set_var("XDG_RUNTIME_DIR", &dir);
        RuntimeDir(Some(dir))
    }
}

impl Drop for RuntimeDir {
    fn drop(&mut self) {
        if let Some(dir) = &self.0 {
            let _ = std::fs::remove_dir_all(dir);
        }
    }
}

/// The app's model from `--model`: read, and checked to load (its errors said here, with
/// file, line and field, before any window opens).
fn app_source(arg: &ModelArg) -> Result<crate::runner::Source> {
    let (text, name, base) = model_source(arg)?;
    let source = crate::runner::Source { text, name, base };
    let model = source.model(&Variation::default())?;
    // the app shows a passive flexion: a model that cannot run one is refused here
    passive_flexion::check(
        &model,
        &FlexionOptions::from_model(&model, Solver::QuasiStatic),
    )?;
    Ok(source)
}

/// Opens the planning app on a model.
fn run_app(source: crate::runner::Source) -> Result<()> {
    let title = if source.name == BUILTIN_NAME {
        "genu — TKA ligament balancing".to_string()
    } else {
        format!("genu — {}", source.name)
    };
    let source = std::sync::Arc::new(source);
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title(title),
        ..Default::default()
    };
    eframe::run_native(
        "genu",
        options,
        Box::new(move |cc| {
            Ok(Box::new(crate::app::GenuApp::new(
                source,
                &cc.egui_ctx,
                false,
            )))
        }),
    )
    .map_err(|e| anyhow!("the app could not start: {e}"))
}

/// Every generated mesh with its file name.
pub fn generated_meshes() -> Vec<(&'static str, TriMesh)> {
    let p = ImplantParams::default();
    vec![
        ("femoral_component.obj", p.femoral_component()),
        ("insert_medial.obj", p.insert_half(Side::Medial)),
        ("insert_lateral.obj", p.insert_half(Side::Lateral)),
        ("tibial_tray.obj", p.tray()),
        ("femur.obj", femur_bone(&p)),
        ("tibia.obj", tibia_bone(&p)),
    ]
}

fn write_meshes(out: &Path) -> Result<()> {
    for (name, mesh) in generated_meshes() {
        let path = out.join(name);
        let header = format!(
            "genu {} generated mesh: {name}\nunits: mm; frames: see genu_core::geometry::implant",
            env!("CARGO_PKG_VERSION")
        );
        write_atomic(&path, mesh.to_obj_mm(&header).as_bytes())?;
        eprintln!(
            "wrote {} ({} vertices, {} triangles)",
            path.display(),
            mesh.vertices.len(),
            mesh.faces.len()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::progress_line;

    /// The time left is the time so far per configuration times those still to run; the bar
    /// fills in proportion; no estimate before the first or after the last.
    #[test]
    fn progress_estimates_the_time_left_at_the_pace_so_far() {
        assert_eq!(
            progress_line(5, 20, 2.0),
            format!(
                "[{}{}] 5/20 configurations, 2.0 s, about 6.0 s left",
                "#".repeat(7),
                " ".repeat(23)
            )
        );
        assert!(progress_line(10, 20, 42.0).ends_with(", about 42 s left"));
        assert!(!progress_line(0, 20, 0.0).contains("left"));
        assert_eq!(
            progress_line(20, 20, 8.04),
            format!("[{}] 20/20 configurations, 8.0 s", "#".repeat(30))
        );
    }
}
