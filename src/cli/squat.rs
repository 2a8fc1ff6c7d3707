//! `genu squat`: the lower-limb squat with a TKA (thesis §3.3) into a CSV and its sidecar.

use crate::output::{check_writable, sidecar, write_atomic, write_with_sidecar};
use crate::source::Source;
use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use genu_core::scenario::squat::{run as run_squat, SquatOptions, SquatSolver};
use std::path::PathBuf;
use std::time::Instant;

/// The insert design of the built-in squat model.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Design {
    /// Medial-pivot: a congruent medial compartment, a flat lateral middle.
    Mp,
    /// Ultra-congruent: symmetric and congruent.
    Uc,
}

/// The squat's solver.
#[derive(ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum SquatSolverArg {
    /// Implicit dynamics (BDF2) with the PID law.
    Dynamic,
    /// Equilibrium at each row's time, the hip on its setpoint.
    QuasiStatic,
}

#[derive(Args, Debug)]
pub(super) struct SquatArgs {
    /// The built-in squat model's insert (ignored with --model).
    #[arg(long, value_enum, default_value = "uc")]
    pub(super) design: Design,
    /// A squat model file (TOML with `[scenario] kind = "squat"`, docs/model-format.md).
    #[arg(long)]
    pub(super) model: Option<PathBuf>,
    /// Solver: dynamic (the PID law, inertia, damping; thesis §3.3) or quasi-static (the hip
    /// held on its setpoint at each row, the quadriceps' force the unknown: the PID's ideal
    /// limit, no inertia).
    #[arg(long, value_enum, default_value = "dynamic")]
    pub(super) solver: SquatSolverArg,
    /// Output CSV: one row every record_every_ms (5 ms) to the stop at 90° flexion (time_s,
    /// flexion_deg, hip_height_mm, setpoint_mm, pid_error_mm, quad_total_N, each head's force,
    /// tf_force_N and its 5 Hz zero-phase filtered value, tf_force_bw, per compartment force,
    /// peak pressure and area, pf_force_N, tendon_femur_N, pl_force_N, every bundle); a
    /// `<out>.json` sidecar records version, model hash and settings; `<out>_degrees.csv` the
    /// rows at each whole degree of flexion (the first at or beyond it); `<out>_pressure.csv`
    /// (flexion_deg, compartment, element, x_mm, z_mm, pressure_MPa: every element in contact,
    /// at each whole degree) and `<out>_pressure.png` (the maps at 10°, 45°, 90°, one scale).
    #[arg(long)]
    pub(super) out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    pub(super) force: bool,
}

/// Runs `genu squat`.
pub(super) fn run(a: SquatArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let (pressure_csv, pressure_png) = (
        with_suffix(&a.out, "_pressure.csv"),
        with_suffix(&a.out, "_pressure.png"),
    );
    check_writable(&pressure_csv, a.force)?;
    check_writable(&pressure_png, a.force)?;
    let degrees_csv = with_suffix(&a.out, "_degrees.csv");
    check_writable(&degrees_csv, a.force)?;
    let source = squat_source(a.design, a.model.as_deref())?;
    let model = source.model(&Default::default())?;
    let mut opts = SquatOptions::from_model(&model)?;
    opts.solver = match a.solver {
        SquatSolverArg::Dynamic => SquatSolver::Dynamic,
        SquatSolverArg::QuasiStatic => SquatSolver::QuasiStatic,
    };
    let solver_name = match opts.solver {
        SquatSolver::Dynamic => "dynamic",
        SquatSolver::QuasiStatic => "quasi-static",
    };
    eprintln!(
        "genu squat: {} — to {}° of flexion or {} s ({solver_name}; the setpoint reaches {:.1}° with the knee as a hinge)",
        model.name, opts.settings.stop_flexion_deg, opts.settings.end_s, opts.settings.hinge_reach_deg
    );
    let t = Instant::now();
    let squat = run_squat(&model, &opts)?;
    let record = &squat.record;
    let ms = t.elapsed().as_secs_f64() * 1e3;
    let s = &opts.settings;
    let d = &opts.dynamic;
    let meta = serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": crate::metadata::model_card(&model),
        "scenario": {
            "kind": "squat", "controller": s.controller, "end_s": s.end_s,
            "stop_flexion_deg": s.stop_flexion_deg, "record_every_ms": s.record_every_s * 1e3,
            "body_weight_kg": s.body_weight_kg, "start_flexion_deg": s.start_flexion_deg,
            "hinge_reach_deg": s.hinge_reach_deg,
            "tf_force_filt": "Butterworth order 2, 5 Hz, zero phase",
        },
        "solver": match opts.solver {
            SquatSolver::Dynamic => serde_json::json!({ "kind": "dynamic", "atol_mm": d.atol_m * 1e3,
                "atol_deg": d.atol_rad.to_degrees(), "h_max_s": d.h_max, "scheme": "BDF2, variable step" }),
            SquatSolver::QuasiStatic => serde_json::json!({ "kind": "quasi-static",
                "tol_force_N": opts.quasi_static.tol_force_n, "tol_torque_Nm": opts.quasi_static.tol_torque_nm,
                "controller": "ideal limit: the hip on its setpoint, the force the unknown",
                "viscous_damping": false }),
        },
        "run": { "wall_ms": ms.round(), "rows": record.rows.len() },
        "tracking": tracking(&squat),
    });
    if tracking(&squat)["flagged"] == true {
        eprintln!(
            "genu squat: warning: the hip strayed {:.1} % of its travel from the setpoint (over 5 %; the sidecar's tracking flags it)",
            tracking(&squat)["percent_of_travel"].as_f64().unwrap_or(f64::NAN)
        );
    }
    write_with_sidecar(&a.out, record.to_csv().as_bytes(), &meta)?;
    write_atomic(&pressure_csv, squat.pressure_csv().as_bytes())?;
    write_atomic(&degrees_csv, squat.by_degree().to_csv().as_bytes())?;
    let top = crate::pressure_map::draw(
        &squat,
        &[10.0, 45.0, 90.0],
        &format!(
            "{} — tibiofemoral pressure (genu {})",
            model.name,
            env!("CARGO_PKG_VERSION")
        ),
        2.8,
        None,
        &pressure_png,
    )?;
    let last = |c: &str| {
        record
            .values(c)
            .and_then(|v| v.last().copied())
            .unwrap_or(f64::NAN)
    };
    eprintln!(
        "wrote {} ({} rows to {:.1}° at {:.3} s; TF {:.0} N = {:.2} BW, quadriceps {:.0} N; {ms:.0} ms) and {}",
        a.out.display(),
        record.rows.len(),
        last("flexion_deg"),
        last("time_s"),
        last("tf_force_filt_N"),
        last("tf_force_bw"),
        last("quad_total_N"),
        meta_path.display()
    );
    eprintln!(
        "wrote {} (the rows at each whole degree), {} (every element in contact at each degree) and {} (10°, 45°, 90°; 0–{top:.1} MPa)",
        degrees_csv.display(),
        pressure_csv.display(),
        pressure_png.display()
    );
    Ok(())
}

/// The squat model file `model`, or the built-in one with the insert `design`.
pub(super) fn squat_source(design: Design, model: Option<&std::path::Path>) -> Result<Source> {
    Ok(match model {
        Some(p) => Source::from_file(p)?,
        None => {
            let d = match design {
                Design::Mp => "mp",
                Design::Uc => "uc",
            };
            match Source::builtin_squat(d) {
                Some(s) => s,
                None => bail!("no built-in squat model for the design '{d}'"),
            }
        }
    })
}

/// `path` with `suffix` in place of its extension (`run.csv` → `run_pressure.csv`).
fn with_suffix(path: &std::path::Path, suffix: &str) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!("{stem}{suffix}"))
}

/// How closely the hip followed its setpoint: the largest error and the travel (mm), the error
/// as a percentage of the travel, flagged over 5 %.
pub(super) fn tracking(squat: &genu_core::scenario::squat::Squat) -> serde_json::Value {
    let t = squat.tracking();
    serde_json::json!({
        "max_error_mm": t.max_error_mm,
        "travel_mm": t.travel_mm,
        "percent_of_travel": t.percent_of_travel(),
        "flagged": t.percent_of_travel() > 5.0,
    })
}
