//! The arguments several subcommands share: the model, an implant variation, the solver.

use crate::source::Source;
use clap::{Args, ValueEnum};
use genu_core::model::Variation;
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

/// One implant placement (the surgeon's levers), in the clinical convention: the same signs
/// for a left and a right knee.
#[derive(Args, Debug)]
pub(super) struct VariationArgs {
    /// Varus/valgus tilt of the tibial component (deg, −6…6): positive = varus (medial side
    /// lower), negative = valgus.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) varus: f64,
    /// Tibial slope change (deg, −6…6): positive = more posterior slope, negative = anterior.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) slope: f64,
    /// Insert thickness change (mm, −3…3): positive = thicker.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) thickness: f64,
    /// Tibial component rotation about the tray normal (deg, −10…10): positive = external (its
    /// anterior edge turned laterally), negative = internal.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) tibial_rotation: f64,
    /// Femoral component rotation about the femur's long axis (deg, −6…6): positive = external
    /// (the anterior flange turned laterally: the posterior medial condyle moves anteriorly),
    /// negative = internal.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) femoral_rotation: f64,
    /// Femoral component flexion (deg, −5…5): positive = flexed (turned about the flexion
    /// axis's centre as the femur turns in knee flexion: the distal condyles move anteriorly),
    /// negative = extended.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) femoral_flexion: f64,
    /// Distal femoral resection change (mm, −3…3): positive = more bone resected (the
    /// component and the extension joint line move proximally: a looser extension gap).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) distal_resection: f64,
    /// Posterior femoral resection change (mm, −3…3): positive = more bone resected (the
    /// component moves anteriorly: a looser flexion gap).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub(super) posterior_resection: f64,
}

impl VariationArgs {
    pub(super) fn variation(&self) -> Variation {
        Variation {
            varus_deg: self.varus,
            slope_deg: self.slope,
            thickness_mm: self.thickness,
            tibial_rotation_deg: self.tibial_rotation,
            femoral_rotation_deg: self.femoral_rotation,
            femoral_flexion_deg: self.femoral_flexion,
            distal_resection_mm: self.distal_resection,
            posterior_resection_mm: self.posterior_resection,
        }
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
