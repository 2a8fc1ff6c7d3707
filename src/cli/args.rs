//! The arguments several subcommands share: the model, an implant variation, the solver.

use crate::source::Source;
use clap::{Args, ValueEnum};
use genu_core::model::Variation;
use genu_core::planning::{Configuration, Plan};
use genu_core::scenario::passive_flexion::Solver;
use std::path::PathBuf;

#[derive(Copy, Clone, Debug, ValueEnum, PartialEq, Eq)]
pub(super) enum SolverArg {
    /// Newton equilibrium at each angle (fast; the default).
    QuasiStatic,
    /// Implicit dynamics: 0.5 s settling, then the 10 s quintic drive.
    Dynamic,
}

/// The solver of a simulation or a sweep: either one, or the quasi-static one with the dynamic
/// one standing in where it fails.
#[derive(Copy, Clone, Debug, ValueEnum, PartialEq, Eq)]
pub(super) enum RunSolverArg {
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
    pub(super) fn first(self) -> Solver {
        match self {
            RunSolverArg::Dynamic => Solver::Dynamic,
            RunSolverArg::QuasiStatic | RunSolverArg::Auto => Solver::QuasiStatic,
        }
    }
}

#[derive(Args, Debug)]
pub(super) struct ModelArg {
    /// Model file (TOML, docs/model-format.md). Default: the built-in balanced TKA model.
    #[arg(long)]
    pub(super) model: Option<PathBuf>,
}

/// The configuration a command runs: a plan file, the surgeon's levers and releases (given
/// as well as a plan, they override its values), in the clinical convention: the same signs
/// for a left and a right knee.
#[derive(Args, Debug)]
pub(super) struct PlanArgs {
    /// A plan file (TOML, docs/model-format.md "Plan files": levers, releases, objective,
    /// uncertainty; `genu balance` writes one). Refused on a model other than the one it was
    /// made on. The lever and release flags below override its values.
    #[arg(long)]
    pub(super) plan: Option<PathBuf>,
    /// Varus/valgus tilt of the tibial component (deg, −6…6; default 0): positive = varus
    /// (medial side lower), negative = valgus.
    #[arg(long, allow_negative_numbers = true)]
    pub(super) varus: Option<f64>,
    /// Tibial slope change (deg, −6…6; default 0): positive = more posterior slope, negative =
    /// anterior.
    #[arg(long, allow_negative_numbers = true)]
    pub(super) slope: Option<f64>,
    /// Insert thickness change (mm, −3…3; default 0): positive = thicker.
    #[arg(long, allow_negative_numbers = true)]
    pub(super) thickness: Option<f64>,
    /// Tibial component rotation about the tray normal (deg, −10…10; default 0): positive =
    /// external (its anterior edge turned laterally), negative = internal.
    #[arg(long, allow_negative_numbers = true)]
    pub(super) tibial_rotation: Option<f64>,
    /// Femoral component rotation about the femur's long axis (deg, −6…6; default 0): positive
    /// = external (the anterior flange turned laterally: the posterior medial condyle moves
    /// anteriorly), negative = internal.
    #[arg(long, allow_negative_numbers = true)]
    pub(super) femoral_rotation: Option<f64>,
    /// Femoral component flexion (deg, −5…5; default 0): positive = flexed (turned about the
    /// flexion axis's centre as the femur turns in knee flexion: the distal condyles move
    /// anteriorly), negative = extended.
    #[arg(long, allow_negative_numbers = true)]
    pub(super) femoral_flexion: Option<f64>,
    /// Distal femoral resection change (mm, −3…3; default 0): positive = more bone resected
    /// (the component and the extension joint line move proximally: a looser extension gap).
    #[arg(long, allow_negative_numbers = true)]
    pub(super) distal_resection: Option<f64>,
    /// Posterior femoral resection change (mm, −3…3; default 0): positive = more bone resected
    /// (the component moves anteriorly: a looser flexion gap).
    #[arg(long, allow_negative_numbers = true)]
    pub(super) posterior_resection: Option<f64>,
    /// Implant size change in the model's size catalogue (whole steps, e.g. −1 = one size
    /// smaller; default 0): the femoral component and the inserts scaled alike to that size,
    /// the tray in its plane. Needs `size_scales` and `size` in the model's `[implant]`.
    #[arg(long, allow_negative_numbers = true)]
    pub(super) implant_size: Option<i64>,
    /// Run the model as the other knee (a left knee's file as a right knee, or the reverse):
    /// everything mirrored through the sagittal plane; the levers keep their clinical signs.
    #[arg(long)]
    pub(super) other_side: bool,
    /// A bundle's release: its zero-load length changed by PCT % (−10…10; positive = released,
    /// longer; negative = tightened), e.g. `--release aMCL=3`; repeatable.
    #[arg(long, value_name = "BUNDLE=PCT", allow_hyphen_values = true)]
    pub(super) release: Vec<String>,
}

/// A command's configuration, and the plan file it came from if any.
pub(super) struct Resolved {
    /// The levers and releases to run.
    pub(super) configuration: Configuration,
    /// The plan file read (its objective and uncertainty settings), if one was given.
    pub(super) plan: Option<Plan>,
}

impl PlanArgs {
    /// The lever flags, in [`Variation::LEVERS`]' order.
    fn levers(&self) -> [Option<f64>; 9] {
        [
            self.varus,
            self.slope,
            self.thickness,
            self.tibial_rotation,
            self.femoral_rotation,
            self.femoral_flexion,
            self.distal_resection,
            self.posterior_resection,
            self.implant_size.map(|s| s as f64),
        ]
    }

    /// The configuration for `source`: the plan's (checked against the model's text), then
    /// the flags given; every value checked against its range.
    pub(super) fn resolve(&self, source: &Source) -> anyhow::Result<Resolved> {
        let plan = match &self.plan {
            None => None,
            Some(path) => {
                let plan = Plan::load(path)?;
                let hash = format!("{:016x}", genu_core::model::text_hash(&source.text));
                if hash != plan.plan.model_fnv1a64 {
                    anyhow::bail!(
                        "{}: the plan was made on model '{}' (hash {}), not on '{}' (hash {hash}): give the model it was made on (--model)",
                        path.display(),
                        plan.plan.model,
                        plan.plan.model_fnv1a64,
                        source.name
                    );
                }
                Some(plan)
            }
        };
        let mut configuration = plan.as_ref().map(Plan::configuration).unwrap_or_default();
        for (lever, value) in Variation::LEVERS.iter().zip(self.levers()) {
            if let Some(v) = value {
                lever.set(&mut configuration.levers, v);
            }
        }
        if self.other_side {
            configuration.levers.other_side = true;
        }
        configuration.levers.validate()?;
        for r in &self.release {
            let parsed = r
                .split_once('=')
                .and_then(|(b, p)| Some((b.trim(), p.trim().parse::<f64>().ok()?)))
                .filter(|(b, p)| !b.is_empty() && p.is_finite());
            let Some((bundle, pct)) = parsed else {
                anyhow::bail!("--release '{r}': expected BUNDLE=PCT, e.g. aMCL=3");
            };
            if pct.abs() > genu_core::planning::plan::MAX_RELEASE_PCT {
                anyhow::bail!(
                    "--release '{r}': {pct} % is outside the supported range −10 … +10 %"
                );
            }
            configuration.releases_pct.insert(bundle.to_string(), pct);
        }
        Ok(Resolved {
            configuration,
            plan,
        })
    }
}

impl ModelArg {
    /// The model file given, or the built-in model.
    pub(super) fn source(&self) -> anyhow::Result<Source> {
        Source::from_option(self.model.as_deref())
    }
}

impl SolverArg {
    /// The solver it names.
    pub(super) fn solver(self) -> Solver {
        match self {
            SolverArg::QuasiStatic => Solver::QuasiStatic,
            SolverArg::Dynamic => Solver::Dynamic,
        }
    }
}

/// A run's error; a stalled quasi-static solve points to the dynamic solver, which converges
/// where it does not (rare corners of the range: a thick insert under a tilted tray, the tibia
/// on one contact at several hundred newtons; docs/validation.md). `what` the run was of;
/// `auto`: whether the command offers `--solver auto`.
pub(super) fn to_dynamic(
    solver: Solver,
    e: genu_core::Error,
    what: &str,
    auto: bool,
) -> anyhow::Error {
    match solver {
        Solver::QuasiStatic if e.is_solver_failure() => {
            let or_auto = if auto {
                ", or --solver auto to run it only where the quasi-static one fails"
            } else {
                ""
            };
            anyhow::anyhow!("{e}\n  (the dynamic solver may get through this {what}: --solver dynamic{or_auto})")
        }
        _ => anyhow::Error::from(e),
    }
}

/// The worker threads a `--threads` flag asks for: all cores without one; refused outside
/// 1…[`super::sweep::MAX_THREADS`] (each thread holds a model; beyond the cores they gain
/// nothing), naming the machine's cores.
pub(super) fn threads(flag: Option<usize>) -> anyhow::Result<usize> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = flag.unwrap_or(cores);
    let max = super::sweep::MAX_THREADS;
    if !(1..=max).contains(&threads) {
        anyhow::bail!("--threads {threads}: expected 1 to {max} worker threads (this machine has {cores} cores)");
    }
    Ok(threads)
}
