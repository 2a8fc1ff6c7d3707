//! Passive flexion (thesis §3.2.2.1): the dummy part turns on its driven revolute joint and
//! the motion-agent bushing pulls the tibia after it; the tibia is otherwise held only by
//! the contacts and ligaments. One row per `step_deg` of the driven angle.
//!
//! Quasi-static: equilibrium at each driver angle θ_k, at the time t_k the dynamic drive
//! reaches it, with velocities `(q_k − q_{k−1})/(t_k − t_{k−1})` for the damping and friction
//! (so the two solvers contain the same forces). Warm start by quadratic extrapolation of the
//! last three solutions (linear from two); every run starts from the assembled pose. Dynamic: BDF2,
//! settling until the drive starts from the static equilibrium at the first angle (from the
//! assembly where Newton finds none there), rows at the times t_k.

use crate::analysis::jcs::grood_suntay;
use crate::error::{Error, Result};
use crate::force::Category;
use crate::mech::{BodyId, BodyState, Pose, Workspace};
use crate::model::Model;
use crate::record::Record;
use crate::solve::dynamic::{DynamicOptions, Integrator};
use crate::solve::quasi_static::{Previous, StaticOptions, StaticSolver};

/// Which solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Solver {
    /// Newton equilibrium at each angle.
    QuasiStatic,
    /// Implicit dynamics through the whole drive.
    Dynamic,
}

/// Settings of a passive flexion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlexionOptions {
    /// First driver angle (deg).
    pub start_deg: f64,
    /// Last driver angle (deg).
    pub end_deg: f64,
    /// Row step (deg).
    pub step_deg: f64,
    /// Solver.
    pub solver: Solver,
    /// Quasi-static settings.
    pub static_options: StaticOptions,
    /// Dynamic settings.
    pub dynamic_options: DynamicOptions,
    /// Compartment force below which its contact point is left empty (N).
    pub liftoff_n: f64,
    /// The threads the run's evaluations may use: with 2 or more (and two cores), a helper
    /// thread evaluates every second mesh contact ([`crate::mech::split`]). The numbers are
    /// the same, bit for bit, for any count; runs that go on in parallel (sweeps) keep 1.
    pub threads: usize,
}

impl FlexionOptions {
    /// The model's scenario settings, or 5° → 110° by 1°.
    pub fn from_model(model: &Model, solver: Solver) -> FlexionOptions {
        let (a, b, s) = model
            .scenario
            .as_ref()
            .filter(|s| s.kind.get_ref() == "passive_flexion")
            .map(|s| {
                let v =
                    |x: &Option<toml::Spanned<f64>>, d: f64| x.as_ref().map_or(d, |x| *x.get_ref());
                (
                    v(&s.start_deg, 5.0),
                    v(&s.end_deg, 110.0),
                    v(&s.step_deg, 1.0),
                )
            })
            .unwrap_or((5.0, 110.0, 1.0));
        FlexionOptions {
            start_deg: a,
            end_deg: b,
            step_deg: s,
            solver,
            static_options: StaticOptions::default(),
            dynamic_options: DynamicOptions::default(),
            liftoff_n: 1.0,
            threads: 1,
        }
    }
}

/// Per-angle solver statistics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepStats {
    /// Newton iterations (quasi-static) or steps since the previous row (dynamic).
    pub iterations: usize,
    /// System evaluations.
    pub evaluations: usize,
}

/// What a flexion tells and asks as it goes. Every method has a no-op default, and `()` is
/// the observer that does nothing (a plain run).
pub trait Observer {
    /// A run with `opts` begins; `failure` is the first solver's failure when the stand-in
    /// begins after it ([`run_with`]).
    fn begin(&self, _opts: &FlexionOptions, _failure: Option<&Error>) {}
    /// Asked before each angle (`driver_deg`): `true` ends the run with [`Error::Cancelled`].
    fn cancelled(&self, _driver_deg: f64) -> bool {
        false
    }
    /// Told each angle's solved state (`driver_deg`, the states) after its row is recorded.
    fn solved(&self, _driver_deg: f64, _states: &[BodyState]) {}
}

impl Observer for () {}

/// An observer made of two closures: `begin` as [`Observer::begin`], `cancelled` as
/// [`Observer::cancelled`].
pub struct Hooks<B, C> {
    /// Told when a run begins.
    pub begin: B,
    /// Asked before each angle.
    pub cancelled: C,
}

impl<B: Fn(&FlexionOptions, Option<&Error>), C: Fn(f64) -> bool> Observer for Hooks<B, C> {
    fn begin(&self, opts: &FlexionOptions, failure: Option<&Error>) {
        (self.begin)(opts, failure)
    }
    fn cancelled(&self, driver_deg: f64) -> bool {
        (self.cancelled)(driver_deg)
    }
}

/// A passive flexion as far as it got: the rows of the angles that converged, in order, and
/// what ended it early, if anything (then `record` holds the rows before the failing angle).
#[derive(Debug)]
pub struct Flexion {
    /// The converged rows.
    pub record: Record,
    /// Per row: solver statistics.
    pub stats: Vec<StepStats>,
    /// The settings of the run that counts: the first solver's, or where it failed and the
    /// stand-in ran, the stand-in's.
    pub opts: FlexionOptions,
    /// The driver angle that failed (deg), if a solve failed (not for a refused input).
    pub failed_at_deg: Option<f64>,
    /// What ended the run early.
    pub error: Option<Error>,
    /// Why the first solver did not do, where the stand-in ran.
    pub first_failure: Option<Error>,
}

impl Flexion {
    /// The table of a complete run, or what ended it early.
    pub fn into_record(self) -> Result<Record> {
        match self.error {
            None => Ok(self.record),
            Some(e) => Err(e),
        }
    }
}

/// Runs the passive flexion with `opts` and returns its table (no stand-in, no observer).
pub fn run(model: &Model, opts: &FlexionOptions) -> Result<Record> {
    run_with(model, opts, None, &()).into_record()
}

/// The one flexion runner: runs with `first` and, where that fails as a solver
/// ([`Error::is_solver_failure`]: it did not converge or its state became non-finite; not a
/// cancelled run or a refused model) and a `standin` is given, again with the stand-in's
/// settings — the rule the app, `genu simulate --solver auto` and `genu sweep --solver auto`
/// follow. `observer` is told when each run begins and asked before each angle of either.
pub fn run_with(
    model: &Model,
    first: &FlexionOptions,
    standin: Option<&FlexionOptions>,
    observer: &dyn Observer,
) -> Flexion {
    observer.begin(first, None);
    let flexion = run_once(model, first, observer);
    match (standin, flexion.error) {
        (Some(d), Some(e)) if e.is_solver_failure() => {
            observer.begin(d, Some(&e));
            Flexion {
                first_failure: Some(e),
                ..run_once(model, d, observer)
            }
        }
        (_, error) => Flexion { error, ..flexion },
    }
}

/// The columns of a flexion record of `model` (the same for every implant variation of it).
pub fn columns(model: &Model) -> Vec<String> {
    Layout::new(model).columns
}

/// One run with `opts`, keeping the rows solved before a failure.
fn run_once(model: &Model, opts: &FlexionOptions, observer: &dyn Observer) -> Flexion {
    let v = model.variation;
    let _activity = crate::activity::Scope::enter(format!(
        "passive flexion of '{}' ({} solver), {}",
        model.name,
        match opts.solver {
            Solver::QuasiStatic => "quasi-static",
            Solver::Dynamic => "dynamic",
        },
        v.describe()
    ));
    let layout = Layout::new(model);
    let mut flexion = Flexion {
        record: Record::new(layout.columns.clone()),
        stats: Vec::new(),
        opts: *opts,
        failed_at_deg: None,
        error: None,
        first_failure: None,
    };
    if let Err(e) = flex_into(model, opts, observer, &layout, &mut flexion) {
        flexion.error = Some(e);
    }
    flexion
}

/// What a passive flexion of `model` with `opts` needs before its first angle: the driven joint
/// it turns (returned) and a range of angles (errors say which is missing).
pub fn check<'a>(model: &'a Model, opts: &FlexionOptions) -> Result<&'a crate::model::DrivenJoint> {
    let drive_name = model
        .scenario
        .as_ref()
        .and_then(|s| s.drive_joint.as_ref())
        .map(|d| d.get_ref().clone());
    let dj = model
        .drives
        .iter()
        .find(|d| drive_name.as_ref().is_none_or(|n| &d.name == n))
        .ok_or_else(|| Error::InvalidParameter {
            name: "model".into(),
            message: match model.squat {
                Some(_) => format!(
                    "'{}' is a squat ([scenario] kind = \"squat\"), not a passive flexion: run it with `genu squat --model`",
                    model.name
                ),
                None => "the model has no driven joint for a passive flexion".into(),
            },
        })?;
    row_count(opts.start_deg, opts.end_deg, opts.step_deg)?;
    Ok(dj)
}

/// The most rows (driver angles) a flexion may have: every one is solved and kept.
pub const MAX_ROWS: usize = 100_000;

/// The number of rows of a flexion from `start` to `end` by `step` (deg), checked before
/// anything is allocated: a positive finite step, an end at or above the start, at most
/// [`MAX_ROWS`].
pub fn row_count(start: f64, end: f64, step: f64) -> Result<usize> {
    // false for a NaN too
    if !(step > 0.0 && step.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "step_deg".into(),
            message: format!("expected a positive step, found {step}°"),
        });
    }
    if !(end >= start && start.is_finite() && end.is_finite()) {
        return Err(Error::InvalidParameter {
            name: "end_deg".into(),
            message: format!("expected an end at or above the start ({start}°), found {end}°"),
        });
    }
    let rows = ((end - start) / step + 1e-9).floor() + 1.0;
    if rows > MAX_ROWS as f64 {
        // numbers far from 1 in exponent form: a step of 1e-300° printed whole is 300 digits
        // (to four significant digits, trailing zeros dropped)
        let short = |x: f64| {
            if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
                let t = format!("{x:.3e}");
                let (mantissa, exponent) = t.split_once('e').unwrap_or((&t, "0"));
                let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
                format!("{mantissa}e{exponent}")
            } else {
                format!("{x}")
            }
        };
        return Err(Error::InvalidParameter {
            name: "step_deg".into(),
            message: format!(
                "{}° to {}° by {}° would be {} rows; at most {MAX_ROWS}: take a larger step",
                short(start),
                short(end),
                short(step),
                short(rows)
            ),
        });
    }
    Ok(rows as usize)
}

/// The flexion's loop: appends each converged angle's row to `flexion`; on a failed solve,
/// sets `flexion.failed_at_deg` and returns the error.
fn flex_into(
    model: &Model,
    opts: &FlexionOptions,
    observer: &dyn Observer,
    layout: &Layout,
    flexion: &mut Flexion,
) -> Result<()> {
    let sys = &model.system;
    let scenario = format!("passive flexion ({})", model.name);
    let dj = check(model, opts)?;
    let n = row_count(opts.start_deg, opts.end_deg, opts.step_deg)?;
    let angles: Vec<f64> = (0..n)
        .map(|k| opts.start_deg + k as f64 * opts.step_deg)
        .collect();
    let times: Vec<f64> = angles
        .iter()
        .map(|a| dj.drive.time_of(a.to_radians()))
        .collect();
    let Flexion {
        record,
        stats,
        failed_at_deg,
        ..
    } = flexion;
    stats.reserve(n);
    let mut run = |helper: Option<crate::mech::split::Helper>| -> Result<()> {
        // every run starts with a fresh workspace (no warm start from what ran before)
        match opts.solver {
            Solver::QuasiStatic => {
                let mut solver = StaticSolver::new(sys, opts.static_options);
                solver.set_helper(sys, helper);
                // (angle, time, states) of the last two converged steps, requested or intermediate
                let mut history: Vec<(f64, f64, Vec<BodyState>)> = Vec::new();
                for (&a, &t) in angles.iter().zip(&times) {
                    crate::activity::at(crate::activity::Step::AngleDeg(a));
                    let at = format!("driver {a:.1}°");
                    if observer.cancelled(a) {
                        return Err(Error::Cancelled {
                            scenario: scenario.clone(),
                            at,
                        });
                    }
                    let (states, report) = solve_angle(
                        model,
                        dj,
                        &mut solver,
                        &mut history,
                        (a, t),
                        (&scenario, &at),
                        0,
                    )
                    .inspect_err(|_| *failed_at_deg = Some(a))?;
                    let resid = crate::solve::residual_norms(sys, solver.residual());
                    record.rows.push(layout.row(
                        model,
                        &states,
                        &solver.outputs,
                        a,
                        resid,
                        opts.liftoff_n,
                    ));
                    observer.solved(a, &states);
                    stats.push(StepStats {
                        iterations: report.iterations,
                        evaluations: report.evaluations,
                    });
                }
            }
            Solver::Dynamic => {
                // the settling starts from the static equilibrium at the first angle, which the
                // drive holds until it starts (from the assembly, the tibia's fall onto the inserts
                // took a tenth of the run's steps); from the assembly where Newton finds none
                let (start, workspace) = {
                    let mut solver = StaticSolver::new(sys, opts.static_options);
                    solver.set_helper(sys, helper.clone());
                    let mut history = Vec::new();
                    match solve_angle(
                        model,
                        dj,
                        &mut solver,
                        &mut history,
                        (angles[0], times[0]),
                        (
                            &scenario,
                            &format!("driver {:.1}° (settling start)", angles[0]),
                        ),
                        0,
                    ) {
                        Ok((mut states, _)) => {
                            for (b, st) in sys.bodies.iter().zip(states.iter_mut()) {
                                if b.dof.is_some() {
                                    st.v = crate::math::Vec3::zeros();
                                    st.w = crate::math::Vec3::zeros();
                                }
                            }
                            (states, solver.into_workspace())
                        }
                        Err(_) => {
                            let mut w = Workspace::new(sys);
                            w.set_helper(sys, helper);
                            (model.assembly.clone(), w)
                        }
                    }
                };
                let mut it =
                    Integrator::with_workspace(sys, 0.0, start, opts.dynamic_options, workspace);
                let mut last = it.report;
                for (&a, &t) in angles.iter().zip(&times) {
                    crate::activity::at(crate::activity::Step::AngleDeg(a));
                    if observer.cancelled(a) {
                        return Err(Error::Cancelled {
                            scenario: scenario.clone(),
                            at: format!("driver {a:.1}°"),
                        });
                    }
                    it.advance_to(sys, t, &scenario)
                        .inspect_err(|_| *failed_at_deg = Some(a))?;
                    let mut loads = crate::mech::Loads::new(sys.ndof, false);
                    let mut out = vec![0.0; *sys.output_offsets.last().unwrap_or(&0)];
                    it.evaluate_current(sys, &mut loads, &mut out);
                    let resid = (0.0, 0.0);
                    record
                        .rows
                        .push(layout.row(model, &it.states, &out, a, resid, opts.liftoff_n));
                    observer.solved(a, &it.states);
                    stats.push(StepStats {
                        iterations: it.report.steps - last.steps,
                        evaluations: it.report.newton_iterations - last.newton_iterations,
                    });
                    last = it.report;
                }
            }
        }
        Ok(())
    };
    if opts.threads >= 2 {
        crate::mech::split::with_helper(sys, run)
    } else {
        run(None)
    }
}

/// The first solve of a flexion, from the assembly, may take this many times the solver's
/// `max_iterations`.
const FIRST_SOLVE_ITERATIONS: usize = 4;

/// Solves the equilibrium at driver angle `a` (deg, time `t`), warm-started from `history`;
/// when Newton fails, the step from the last converged angle is halved (up to 5 times), the
/// intermediate solutions serving only as warm starts. Appends the solution to `history`.
/// `(scenario, at)` name the step in errors; `depth` counts the halvings so far.
fn solve_angle(
    model: &Model,
    dj: &crate::model::DrivenJoint,
    solver: &mut StaticSolver,
    history: &mut Vec<(f64, f64, Vec<BodyState>)>,
    (a, t): (f64, f64),
    (scenario, at): (&str, &str),
    depth: usize,
) -> Result<(Vec<BodyState>, crate::solve::quasi_static::StaticReport)> {
    let sys = &model.system;
    let mut states = match history.len() {
        0 => model.assembly.clone(),
        // carry the free bodies along with the driver's rotation
        1 => {
            let rot = crate::math::exp_so3(&(dj.axis * (a - history[0].0).to_radians()));
            let mut s = history[0].2.clone();
            for (b, st) in sys.bodies.iter().zip(s.iter_mut()) {
                if b.dof.is_some() {
                    st.world_from_body = Pose {
                        r: rot * st.world_from_body.r,
                        p: dj.origin + rot * (st.world_from_body.p - dj.origin),
                    };
                }
            }
            s
        }
        // extrapolation through the last two or three solutions (the line or the quadratic:
        // Lagrange weights on the angles, rotations as rotation vectors relative to the last
        // solution), in the driver's rotating frame (the tibia mostly turns with the driver:
        // extrapolating world poses linearly would miss the arc by ≈ r θ², tens of µm — tens
        // of newtons in the stiff contacts)
        n => {
            let k = n.min(3);
            let pts: Vec<&(f64, f64, Vec<BodyState>)> = history[n - k..].iter().rev().collect();
            let angles: Vec<f64> = pts.iter().map(|h| h.0).collect();
            let distinct = (0..k).all(|j| (0..j).all(|m| (angles[j] - angles[m]).abs() > 1e-12));
            // (coinciding angles give no slope: the last solution as it is)
            let weight = |j: usize| -> f64 {
                match distinct {
                    true => (0..k)
                        .filter(|&m| m != j)
                        .map(|m| (a - angles[m]) / (angles[j] - angles[m]))
                        .product(),
                    false => f64::from(j == 0),
                }
            };
            let w: Vec<f64> = (0..k).map(weight).collect();
            let frame = |deg: f64| crate::math::exp_so3(&(dj.axis * deg.to_radians()));
            let frames: Vec<crate::math::Mat3> = angles.iter().map(|&d| frame(d)).collect();
            let f = frame(a);
            let local = |fr: &crate::math::Mat3, st: &BodyState| Pose {
                r: fr.transpose() * st.world_from_body.r,
                p: fr.transpose() * (st.world_from_body.p - dj.origin),
            };
            let mut s = pts[0].2.clone();
            for (i, b) in sys.bodies.iter().enumerate() {
                if b.dof.is_some() {
                    let q: Vec<Pose> = (0..k).map(|j| local(&frames[j], &pts[j].2[i])).collect();
                    let mut xi = crate::math::Vec3::zeros();
                    let mut p = crate::math::Vec3::zeros();
                    for j in 0..k {
                        p += w[j] * q[j].p;
                        if j > 0 {
                            xi += w[j] * crate::math::log_so3(&(q[j].r * q[0].r.transpose()));
                        }
                    }
                    let qp = Pose {
                        r: crate::math::exp_so3(&xi) * q[0].r,
                        p,
                    };
                    s[i].world_from_body = Pose {
                        r: f * qp.r,
                        p: dj.origin + f * qp.p,
                    };
                }
            }
            s
        }
    };
    let (angle, rate) = dj.drive.at(t);
    states[dj.body] = dj.state_at_angle(angle, rate);
    let result = {
        let prev = history.last().filter(|h| t > h.1).map(|h| Previous {
            states: &h.2,
            dt: t - h.1,
        });
        if history.is_empty() {
            // from the assembly the first pose can be millimetres away (a thin insert under
            // a tilted tray: 60–70 capped, line-searched steps): more Newton iterations
            let each = solver.options.max_iterations;
            solver.options.max_iterations = each * FIRST_SOLVE_ITERATIONS;
            let r = solver.solve(sys, &mut states, prev, t, (scenario, at));
            solver.options.max_iterations = each;
            r
        } else {
            solver.solve(sys, &mut states, prev, t, (scenario, at))
        }
    };
    match result {
        Ok(report) => {
            history.push((a, t, states.clone()));
            if history.len() > 3 {
                history.remove(0);
            }
            Ok((states, report))
        }
        Err(e) if depth < 5 && !history.is_empty() => {
            let (a0, _, _) = history[history.len() - 1];
            let mid = 0.5 * (a0 + a);
            let tm = dj.drive.time_of(mid.to_radians());
            solve_angle(
                model,
                dj,
                solver,
                history,
                (mid, tm),
                (scenario, at),
                depth + 1,
            )
            .map_err(|_| e)?;
            solve_angle(
                model,
                dj,
                solver,
                history,
                (a, t),
                (scenario, at),
                depth + 1,
            )
        }
        Err(e) => Err(e),
    }
}

/// Where the columns come from.
struct Layout {
    columns: Vec<String>,
    ligaments: Vec<(usize, String)>,
    /// (output offset, name, sampled body)
    contacts: Vec<(usize, String, BodyId)>,
}

impl Layout {
    fn new(model: &Model) -> Layout {
        let sys = &model.system;
        let ligaments: Vec<(usize, String)> = sys
            .forces
            .iter()
            .enumerate()
            .filter(|(_, f)| f.category() == Category::Ligament)
            .map(|(i, f)| (sys.output_offsets[i], f.name().to_string()))
            .collect();
        let contacts: Vec<(usize, String, BodyId)> = sys
            .forces
            .iter()
            .enumerate()
            .filter(|(_, f)| f.category() == Category::Contact)
            .map(|(i, f)| {
                (
                    sys.output_offsets[i],
                    f.name().to_string(),
                    f.sampled_body().unwrap_or(model.tibia_frame.0),
                )
            })
            .collect();
        let mut columns = vec!["driver_deg".to_string(), "flexion_deg".to_string()];
        for (_, n) in &ligaments {
            columns.push(format!("{n}_force_N"));
            columns.push(format!("{n}_strain"));
        }
        for (_, n, _) in &contacts {
            columns.push(format!("{n}_contact_N"));
        }
        columns.push("total_contact_N".into());
        for (_, n, _) in &contacts {
            columns.push(format!("{n}_ap_mm"));
            columns.push(format!("{n}_ml_mm"));
        }
        for c in [
            "tibia_varus_deg",
            "internal_rotation_deg",
            "anterior_mm",
            "medial_mm",
            "proximal_mm",
            "residual_force_N",
            "residual_torque_Nm",
        ] {
            columns.push(c.into());
        }
        Layout {
            columns,
            ligaments,
            contacts,
        }
    }

    fn row(
        &self,
        model: &Model,
        states: &[BodyState],
        out: &[f64],
        driver: f64,
        resid: (f64, f64),
        liftoff: f64,
    ) -> Vec<Option<f64>> {
        let frame = |(b, p): (BodyId, Pose)| states[b].world_from_body.compose(&p);
        let femur = frame(model.femur_frame);
        let tibia = frame(model.tibia_frame);
        let j = grood_suntay(&femur, &tibia, model.side == "left");
        let mut row = vec![Some(driver), Some(j.flexion_deg)];
        for (o, _) in &self.ligaments {
            row.push(Some(out[*o]));
            row.push(Some(out[o + 1]));
        }
        let mut total = 0.0;
        for (o, _, _) in &self.contacts {
            row.push(Some(out[*o]));
            total += out[*o];
        }
        row.push(Some(total));
        let side = if model.side == "left" { 1.0 } else { -1.0 };
        for (o, _, body) in &self.contacts {
            if out[*o] >= liftoff {
                // contact point: sampled body's COM frame → world → tibia frame
                let world = states[*body]
                    .world_from_body
                    .apply(&(crate::math::Vec3::new(out[o + 2], out[o + 3], out[o + 4]) * 1e-3));
                let p = tibia.inverse_apply(&world);
                row.push(Some(p.x * 1e3));
                row.push(Some(side * p.z * 1e3));
            } else {
                row.push(None);
                row.push(None);
            }
        }
        for v in [
            j.varus_deg,
            j.internal_rotation_deg,
            j.anterior_mm,
            j.medial_mm,
            j.proximal_mm,
            resid.0,
            resid.1,
        ] {
            row.push(Some(v));
        }
        row
    }
}
