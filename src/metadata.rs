//! The metadata written beside every CSV (`<out>.json`): genu's version, the model's
//! source and hash, the scenario and solver settings, and what the run adds.

use genu_core::model::Model;
use genu_core::scenario::passive_flexion::{FlexionOptions, Solver};

/// The solver's name as the command line spells it.
pub fn solver_name(s: Solver) -> &'static str {
    match s {
        Solver::QuasiStatic => "quasi-static",
        Solver::Dynamic => "dynamic",
    }
}

/// A sidecar's `model` entry: the model's name, where it came from and its text's hash.
pub fn model_card(model: &Model) -> serde_json::Value {
    serde_json::json!({ "name": model.name, "source": model.source, "fnv1a64": format!("{:016x}", model.source_hash) })
}

/// Metadata of a run of `model` with `opts`; `extra` is the run's own part (`run`).
pub fn metadata(
    model: &Model,
    opts: &FlexionOptions,
    extra: serde_json::Value,
) -> serde_json::Value {
    serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": model_card(model),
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
