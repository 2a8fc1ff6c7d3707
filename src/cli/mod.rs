//! Command line: `simulate`, `gaps`, `stress`, `balance`, `bands`, `report`, `sweep`, `calibrate`, `squat`, `compare-squat`, `doe`, `tune-pid`, `app`, `render`, `plot`, `mesh`,
//! `check-mesh`, one file
//! each; without a subcommand, the app on the built-in balanced TKA model (or, without a
//! display, its passive flexion with a summary).

mod app;
mod args;
mod balance;
mod bands;
mod calibrate;
mod check_mesh;
mod compare_squat;
mod doe;
mod gaps;
mod mesh;
mod render;
mod report;
mod simulate;
mod squat;
mod stress;
mod sweep;
mod tune_pid;

use anyhow::Result;
use args::ModelArg;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

pub use mesh::generated_meshes;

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
    Simulate(simulate::SimulateArgs),
    /// Many configurations (one at a time or full factorial), in parallel, into one CSV.
    Sweep(sweep::SweepArgs),
    /// Each compartment's gap over the flexion under a tensioner's distraction (100 N a
    /// compartment), with the extension and flexion gaps.
    Gaps(gaps::GapsArgs),
    /// The varus/valgus stress test (the clinical laxity exam): the coronal opening (° and
    /// mm per compartment) under ±10 N·m at 5°, 30°, 60° and 90° of flexion.
    Stress(stress::StressArgs),
    /// Auto-balance: the plan that minimises the objective (medial–lateral difference,
    /// bundles over 50 N, lift-off, gaps, distance from the start plan) moving only the levers
    /// named by --free within their ranges; writes the proposed plan file.
    Balance(balance::BalanceArgs),
    /// Uncertainty bands: a seeded Monte Carlo over the bundles' zero-load lengths,
    /// stiffnesses and attachments — 5–95 % bands of the forces over the flexion and each
    /// criterion's probability (--tornado: which factor moves the balance most).
    Bands(bands::BandsArgs),
    /// One self-contained HTML report of a plan: model card, criteria with their
    /// probabilities, gaps, stress test, forces, uncertainty bands, tornado (research and
    /// education, not a medical device).
    Report(report::ReportArgs),
    /// Tune the bundles' zero-load lengths (Guess & Razu) and write the tuned model.
    Calibrate(calibrate::CalibrateArgs),
    /// Open the planning app on a model (what `genu` without a subcommand does with the
    /// built-in model).
    App {
        #[command(flatten)]
        model: ModelArg,
        /// The plan (and lever flags) the app opens with.
        #[command(flatten)]
        plan: args::PlanArgs,
    },
    /// Render the whole app headless to PNG (no window or display; a GPU or Mesa's software
    /// renderer, Debian's mesa-vulkan-drivers).
    Render(render::RenderArgs),
    /// The lower-limb squat with a TKA (thesis §3.3): a PID-driven quadriceps lowers the hip
    /// to 90° of knee flexion, dynamically; one CSV row every 5 ms.
    Squat(squat::SquatArgs),
    /// The squat on both inserts (MP, UC): both runs' CSVs, their curves overlaid (thesis
    /// Figs. 43–45) and their pressure maps on one scale (Fig. 46).
    CompareSquat(compare_squat::CompareSquatArgs),
    /// The contact parameters' design of experiments on the squat (thesis §2.3.3): every
    /// combination of the factors' levels, each run scored by its tibiofemoral force's power
    /// over 5–50 Hz; the run with the least is the choice.
    Doe(doe::DoeArgs),
    /// Tune the squat controller's PID gains (thesis §2.4: the tendon rule, or Ziegler–Nichols
    /// continuous cycling) by closed-loop runs of the model, and write the tuned model.
    TunePid(tune_pid::TunePidArgs),
    /// Draw the validation figures (thesis Figs. 29–34) as PNG, and their key numbers as CSV.
    Plot {
        #[command(flatten)]
        model: ModelArg,
        /// Output folder.
        #[arg(long, default_value = "docs/figures")]
        out: PathBuf,
    },
    /// Report on a mesh file: its units, closed or open, boundary loops, non-manifold and
    /// inconsistently wound edges, degenerate and sliver triangles, facets against the contact
    /// grid, and what genu can use it for (exit 1 when genu would refuse it).
    CheckMesh(check_mesh::CheckMeshArgs),
    /// Write the generated implant and bone meshes (OBJ, mm), byte-for-byte reproducible.
    Mesh {
        /// Output folder.
        #[arg(long, default_value = "assets/meshes")]
        out: PathBuf,
    },
}

/// What a user sees when genu itself failed (a panic: a bug, whatever the input): what was
/// being done (`args`, the command line) and what went wrong (`what`), and where to report it.
pub fn internal_error_report(args: &[String], what: &str) -> String {
    // `what`: the panic's message and place, then `in: <the run>` on a line of its own
    format!(
        "genu: internal error (a bug in genu, not in your input): {what}\n  while running: {}\n  \
         please report it with this message, genu's version ({}) and the model file if one was given",
        args.join(" "),
        env!("CARGO_PKG_VERSION")
    )
}

/// A test's fault: with `GENU_TEST_PANIC` set, panics where the run in progress on this
/// thread ([`genu_core::activity::current`]) contains its text, e.g. `varus 2°` or
/// `at driver 45.0°` (the test of the report a user sees when genu itself fails; the runs ask
/// this at every angle).
pub(crate) fn injected_fault() {
    static AT: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    let Some(at) = AT.get_or_init(|| std::env::var("GENU_TEST_PANIC").ok()) else {
        return;
    };
    if genu_core::activity::current().is_some_and(|d| d.contains(at.as_str())) {
        panic!("injected fault (GENU_TEST_PANIC)");
    }
}

/// Parses the command line and runs it.
pub fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Simulate(a)) => simulate::run(a),
        Some(Command::Stress(a)) => stress::run(a),
        Some(Command::Gaps(a)) => gaps::run(a),
        Some(Command::Sweep(a)) => sweep::run(a),
        Some(Command::Balance(a)) => balance::run(a),
        Some(Command::Bands(a)) => bands::run(a),
        Some(Command::Report(a)) => report::run(a),
        Some(Command::Calibrate(a)) => calibrate::run(a),
        Some(Command::Squat(a)) => squat::run(a),
        Some(Command::CompareSquat(a)) => compare_squat::run_compare(a),
        Some(Command::Doe(a)) => doe::run(a),
        Some(Command::TunePid(a)) => tune_pid::run(a),
        Some(Command::Mesh { out }) => mesh::write(&out),
        Some(Command::CheckMesh(a)) => check_mesh::run(a),
        Some(Command::Render(a)) => render::run(a),
        Some(Command::App { model, plan }) => {
            let source = app::checked_source(&model)?;
            let r = plan.resolve(&source)?;
            // a release of a bundle the model lacks is refused here, before a window opens
            r.configuration
                .build(&source.text, &source.name, &source.base)?;
            app::open_with(source, Some((r.configuration, r.plan)))
        }
        Some(Command::Plot { model, out }) => {
            let s = model.source()?;
            crate::plot::validation_figures(&s.text, &s.name, &s.base, &out)
        }
        None => app::default_run(),
    }
}

#[cfg(test)]
mod tests {
    use super::internal_error_report;

    #[test]
    fn an_internal_error_says_what_ran_what_failed_and_where_to_report_it() {
        let args = ["genu", "sweep", "--varus=2"].map(String::from);
        let r = internal_error_report(&args, "index out of bounds at src/x.rs:3");
        assert_eq!(
            r,
            format!(
                "genu: internal error (a bug in genu, not in your input): index out of bounds at \
                 src/x.rs:3\n  while running: genu sweep --varus=2\n  please report it with this \
                 message, genu's version ({}) and the model file if one was given",
                env!("CARGO_PKG_VERSION")
            )
        );
    }
}
