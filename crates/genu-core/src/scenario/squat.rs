//! The squat (thesis §3.3.2.2): the model's controller lowers the hip along its setpoint
//! (a quintic descent) while the dynamic solver integrates the leg, from assembly until the knee
//! reaches the stop flexion (Grood–Suntay) or the end time; one row every `record_every_s`.
//! Quasi-statically ([`SquatSolver::QuasiStatic`]) each row is the equilibrium at its time with
//! the hip on the setpoint and the controller's force the unknown (its ideal limit), each solve
//! started from the line through the last two; where Newton finds none from the assembly the
//! leg first settles dynamically until the descent starts.
//!
//! Columns (the model's elements classified by their outputs: a contact reporting a peak
//! pressure is tibiofemoral — an elastic foundation — one reporting a depth a sphere, the
//! patellofemoral one; ligaments whose names end in `PL` are the patellar ligament's bundles):
//! `time_s, flexion_deg, varus_deg, internal_rotation_deg, anterior_mm, hip_height_mm,
//! setpoint_mm, pid_error_mm, pid_clamped, quad_total_N`, each muscle's `<muscle>_N`,
//! `tf_force_N` (the tibiofemoral contacts' sum), `tf_force_filt_N` (Butterworth, order 2,
//! 5 Hz, zero phase, over the run), `tf_force_bw` (in body weights), per tibiofemoral contact
//! `<name>_N`, `<name>_peak_MPa`, `<name>_mean_MPa` (force over area), `<name>_area_mm2`, then
//! `contact_area_mm2` and `cop_x_mm, cop_z_mm` (the centre of pressure, tibial frame), then
//! `pf_force_N`, `tendon_femur_N` (the
//! tendons' pull on their wrapping obstacles), `pl_force_N`; with the condyle spheres and the
//! tray's edge given, `medial_ap_mm, lateral_ap_mm` (Fig. 42: each sphere's centre on the tray
//! from its anterior edge, negative posterior) and `tea_rotation_deg` (the transepicondylar
//! axis's turn about the tibial axis); and each ligament's `<name>_N`.

use crate::analysis::butterworth::Butterworth2;
use crate::analysis::jcs::grood_suntay;
use crate::error::{Error, Result};
use crate::force::Category;
use crate::force::EvalContext;
use crate::mech::{BodyState, EvalOptions, Loads};
use crate::model::{Model, SquatSettings};
use crate::record::Record;
use crate::solve::dynamic::{DynamicOptions, Integrator};
use crate::solve::quasi_static::{Previous, StaticOptions, StaticSolver};

/// How a squat is solved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SquatSolver {
    /// The dynamics with the controller's PID law (thesis §3.3).
    Dynamic,
    /// Equilibrium at each row's time with the hip held on the setpoint, the controller's
    /// force the unknown (its ideal limit; no inertia, damping or stiction peak).
    QuasiStatic,
}

/// A squat's options: the model's settings and the solvers'.
#[derive(Debug, Clone)]
pub struct SquatOptions {
    /// The model's `[scenario]` settings.
    pub settings: SquatSettings,
    /// Which solver.
    pub solver: SquatSolver,
    /// The dynamic solver's settings.
    pub dynamic: DynamicOptions,
    /// The quasi-static solver's settings.
    pub quasi_static: StaticOptions,
}

impl SquatOptions {
    /// The model's squat settings, or an error if it has none.
    pub fn from_model(model: &Model) -> Result<SquatOptions> {
        let settings = model.squat.clone().ok_or_else(|| Error::InvalidParameter {
            name: "scenario".into(),
            message: format!(
                "model '{}' has no squat ([scenario] kind = \"squat\")",
                model.name
            ),
        })?;
        Ok(SquatOptions {
            settings,
            solver: SquatSolver::Dynamic,
            dynamic: DynamicOptions::default(),
            quasi_static: StaticOptions::default(),
        })
    }
}

/// Where each column comes from: output offsets of the elements it reads.
struct Layout {
    columns: Vec<String>,
    /// The controller's outputs (error, force, clamped, wrap) and its muscles' (name, offset).
    controller: usize,
    muscles: Vec<(String, usize)>,
    /// Tibiofemoral contacts (name, offset), patellofemoral (offset), ligaments (name, offset).
    tf: Vec<(String, usize, crate::mech::BodyId)>,
    pf: Vec<usize>,
    ligaments: Vec<(String, usize)>,
}

/// The columns a squat of `model` records (an error if it is not a squat).
pub fn columns(model: &Model) -> Result<Vec<String>> {
    let opts = SquatOptions::from_model(model)?;
    Ok(Layout::new(model, &opts.settings.controller)?.columns)
}

impl Layout {
    fn new(model: &Model, controller: &str) -> Result<Layout> {
        let sys = &model.system;
        let mut layout = Layout {
            columns: Vec::new(),
            controller: usize::MAX,
            muscles: Vec::new(),
            tf: Vec::new(),
            pf: Vec::new(),
            ligaments: Vec::new(),
        };
        for (i, f) in sys.forces.iter().enumerate() {
            let o = sys.output_offsets[i];
            let outs = f.outputs();
            match f.category() {
                Category::Muscle if f.name() == controller => {
                    layout.controller = o;
                    let names = f.output_names();
                    for (k, n) in names.iter().enumerate().skip(outs.len()) {
                        layout.muscles.push((n.clone(), o + k));
                    }
                }
                Category::Contact if outs.contains(&"peak_pressure_MPa") => {
                    let body = f.sampled_body().unwrap_or(model.tibia_frame.0);
                    layout.tf.push((f.name().to_string(), o, body))
                }
                Category::Contact if outs.contains(&"depth_mm") => layout.pf.push(o),
                Category::Ligament => layout.ligaments.push((f.name().to_string(), o)),
                _ => {}
            }
        }
        if layout.controller == usize::MAX {
            return Err(Error::InvalidParameter {
                name: "scenario.controller".into(),
                message: format!("no muscle group driven by controller '{controller}'"),
            });
        }
        let mut c: Vec<String> = [
            "time_s",
            "flexion_deg",
            "varus_deg",
            "internal_rotation_deg",
            "anterior_mm",
            "hip_height_mm",
            "setpoint_mm",
            "pid_error_mm",
            "pid_clamped",
            "quad_total_N",
        ]
        .map(String::from)
        .to_vec();
        c.extend(layout.muscles.iter().map(|(n, _)| n.clone()));
        c.extend(["tf_force_N", "tf_force_filt_N", "tf_force_bw"].map(String::from));
        for (n, _, _) in &layout.tf {
            c.extend([
                format!("{n}_N"),
                format!("{n}_peak_MPa"),
                format!("{n}_mean_MPa"),
                format!("{n}_area_mm2"),
            ]);
        }
        c.extend(["contact_area_mm2", "cop_x_mm", "cop_z_mm"].map(String::from));
        c.extend(["pf_force_N", "tendon_femur_N", "pl_force_N"].map(String::from));
        if model.squat.as_ref().is_some_and(|s| s.condyles.is_some()) {
            c.extend(["medial_ap_mm", "lateral_ap_mm", "tea_rotation_deg"].map(String::from));
        }
        c.extend(layout.ligaments.iter().map(|(n, _)| format!("{n}_N")));
        layout.columns = c;
        Ok(layout)
    }

    /// One row at time `t` (the filtered force is filled in after the run).
    fn row(
        &self,
        model: &Model,
        s: &SquatSettings,
        (t, states, out): (f64, &[BodyState], &[f64]),
        (height, setpoint): (f64, f64),
    ) -> (Vec<Option<f64>>, f64) {
        let frame = |(b, p): (crate::mech::BodyId, crate::mech::Pose)| {
            states[b].world_from_body.compose(&p)
        };
        let j = grood_suntay(
            &frame(model.femur_frame),
            &frame(model.tibia_frame),
            model.side == "left",
        );
        let c = self.controller;
        let quad: f64 = self.muscles.iter().map(|(_, o)| out[*o]).sum();
        let mut row: Vec<Option<f64>> = [
            t,
            j.flexion_deg,
            j.varus_deg,
            j.internal_rotation_deg,
            j.anterior_mm,
            height * 1e3,
            setpoint * 1e3,
            out[c],
            out[c + 2],
            quad,
        ]
        .map(Some)
        .to_vec();
        row.extend(self.muscles.iter().map(|(_, o)| Some(out[*o])));
        let tf: f64 = self.tf.iter().map(|(_, o, _)| out[*o]).sum();
        row.extend([Some(tf), None, Some(tf / (s.body_weight_kg * 9.81))]);
        // the centre of pressure: the compartments' centres (their sampled bodies' COM frames)
        // in the tibial frame, weighted by their forces
        let tibia = frame(model.tibia_frame);
        let (mut area, mut cop) = (0.0, crate::math::Vec3::zeros());
        for (_, o, body) in &self.tf {
            let (f, a) = (out[*o], out[o + 5]);
            let mean = (a > 0.0).then(|| f / a);
            row.extend([Some(f), Some(out[o + 1]), mean, Some(a)]);
            area += a;
            if f > 0.0 {
                let centre = crate::math::Vec3::new(out[o + 2], out[o + 3], out[o + 4]) * 1e-3;
                cop += f * tibia.inverse_apply(&states[*body].world_from_body.apply(&centre));
            }
        }
        let cop = (tf > 0.0).then(|| cop / tf * 1e3);
        row.extend([Some(area), cop.map(|c| c.x), cop.map(|c| c.z)]);
        let pl: f64 = self
            .ligaments
            .iter()
            .filter(|(n, _)| n.ends_with("PL"))
            .map(|(_, o)| out[*o])
            .sum();
        row.extend([
            Some(self.pf.iter().map(|o| out[*o]).sum()),
            Some(out[c + 3]),
            Some(pl),
        ]);
        if let Some((centres, edge)) = s.condyles {
            // Fig. 42: each condyle sphere's centre projected on the tray, measured from its
            // anterior edge along the tibial x; the transepicondylar axis's rotation about the
            // tibial long axis (internal rotation of the tibia positive)
            let (fem, tib) = (frame(model.femur_frame), frame(model.tibia_frame));
            let at = |c: &crate::math::Vec3| tib.inverse_apply(&fem.apply(c));
            let (m, l) = (at(&centres[0]), at(&centres[1]));
            let tea = m - l;
            let sign = if model.side == "left" { -1.0 } else { 1.0 };
            row.extend([
                Some((m.x - edge) * 1e3),
                Some((l.x - edge) * 1e3),
                Some(sign * (-tea.x).atan2(tea.z).to_degrees()),
            ]);
        }
        row.extend(self.ligaments.iter().map(|(_, o)| Some(out[*o])));
        (row, j.flexion_deg)
    }
}

/// One element's pressure in a map: the flexion it was taken at (deg), the contact, the
/// element's index, its centre in the tibial frame (x anterior, z medial; mm) and its pressure
/// (its normal force over its area, as the contact's outputs have it: MPa).
#[derive(Debug, Clone, PartialEq)]
pub struct PressureSample {
    /// Flexion (deg, Grood–Suntay) of the row the map was taken at.
    pub flexion_deg: f64,
    /// The contact's name.
    pub contact: String,
    /// Element index in the contact.
    pub element: usize,
    /// Element centre, tibial frame (mm).
    pub x_mm: f64,
    /// Element centre, tibial frame (mm).
    pub z_mm: f64,
    /// Pressure (MPa, > 0).
    pub pressure_mpa: f64,
}

/// A squat's result: its rows, and the tibiofemoral pressure maps at the first row at or
/// beyond each whole degree of flexion from the start to the stop (non-zero elements only).
#[derive(Debug, Clone)]
pub struct Squat {
    /// The rows (see the module doc).
    pub record: Record,
    /// The pressure maps.
    pub pressures: Vec<PressureSample>,
    /// The rows the maps were taken at: the first at or beyond each whole degree.
    pub degree_rows: Vec<usize>,
}

/// How closely the hip followed its setpoint over a squat.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tracking {
    /// The largest |setpoint − sensor| (mm).
    pub max_error_mm: f64,
    /// The hip's travel: its first height less its lowest (mm).
    pub travel_mm: f64,
}

impl Tracking {
    /// The largest error as a percentage of the travel (0 without travel).
    pub fn percent_of_travel(&self) -> f64 {
        if self.travel_mm > 0.0 {
            100.0 * self.max_error_mm / self.travel_mm
        } else {
            0.0
        }
    }
}

impl Squat {
    /// How closely the hip followed its setpoint (`pid_error_mm`, `hip_height_mm`).
    pub fn tracking(&self) -> Tracking {
        let r = &self.record;
        let max_error_mm = r
            .values("pid_error_mm")
            .unwrap_or_default()
            .iter()
            .fold(0.0f64, |a, e| a.max(e.abs()));
        let h = r.values("hip_height_mm").unwrap_or_default();
        let travel_mm = match (h.first(), h.iter().cloned().reduce(f64::min)) {
            (Some(a), Some(b)) => a - b,
            _ => 0.0,
        };
        Tracking {
            max_error_mm,
            travel_mm,
        }
    }

    /// The rows at each whole degree of flexion (the first row at or beyond it; as the maps).
    pub fn by_degree(&self) -> Record {
        Record {
            columns: self.record.columns.clone(),
            rows: self
                .degree_rows
                .iter()
                .map(|&k| self.record.rows[k].clone())
                .collect(),
        }
    }

    /// The pressure maps as CSV: `flexion_deg,compartment,element,x_mm,z_mm,pressure_MPa`.
    pub fn pressure_csv(&self) -> String {
        let mut s = String::from("flexion_deg,compartment,element,x_mm,z_mm,pressure_MPa\n");
        for p in &self.pressures {
            crate::record::push_f64(&mut s, p.flexion_deg);
            s.push(',');
            s.push_str(&p.contact);
            s.push(',');
            s.push_str(&p.element.to_string());
            for v in [p.x_mm, p.z_mm, p.pressure_mpa] {
                s.push(',');
                crate::record::push_f64(&mut s, v);
            }
            s.push('\n');
        }
        s
    }

    /// The map taken nearest `flexion_deg`, per contact (its samples).
    pub fn map_near(&self, flexion_deg: f64) -> Vec<&PressureSample> {
        let Some(best) = self
            .pressures
            .iter()
            .map(|p| p.flexion_deg)
            .min_by(|a, b| (a - flexion_deg).abs().total_cmp(&(b - flexion_deg).abs()))
        else {
            return Vec::new();
        };
        self.pressures
            .iter()
            .filter(|p| p.flexion_deg == best)
            .collect()
    }
}

/// The tibiofemoral contacts' pressure maps at the current state (see [`PressureSample`]).
fn pressure_maps(
    model: &Model,
    (states, options): (&[BodyState], EvalOptions),
    flexion: f64,
    into: &mut Vec<PressureSample>,
) {
    let sys = &model.system;
    let ctx = EvalContext::new(&sys.bodies, states, options);
    let (tb, tp) = model.tibia_frame;
    let tibia = states[tb].world_from_body.compose(&tp);
    for f in &sys.forces {
        let (Some(map), Some(body)) = (f.pressure_map(&ctx), f.sampled_body()) else {
            continue;
        };
        for (k, (c, p)) in map.into_iter().enumerate() {
            if p > 0.0 {
                let x = tibia.inverse_apply(&states[body].world_from_body.apply(&c));
                into.push(PressureSample {
                    flexion_deg: flexion,
                    contact: f.name().to_string(),
                    element: k,
                    x_mm: x.x * 1e3,
                    z_mm: x.z * 1e3,
                    pressure_mpa: p * 1e-6,
                });
            }
        }
    }
}

/// Runs the squat (see the module doc): the rows up to the stop, with the filtered
/// tibiofemoral force, and the pressure maps.
pub fn run(model: &Model, opts: &SquatOptions) -> Result<Squat> {
    let s = &opts.settings;
    let sys = &model.system;
    let layout = Layout::new(model, &s.controller)?;
    let scenario = format!("squat ({})", model.name);
    let mut record = Record::new(layout.columns.clone());
    let mut pressures = Vec::new();
    let mut degree_rows = Vec::new();
    // the next whole degree to take a pressure map at
    let mut next_map = s.start_flexion_deg.ceil();
    // since when the controller's output has been clamped at its top
    let mut top_since: Option<f64> = None;
    let n = (s.end_s / s.record_every_s + 1e-9).floor() as usize;
    // the state and outputs at each row's time, by the solver asked for
    let mut it = Integrator::new(sys, 0.0, model.assembly.clone(), opts.dynamic);
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap_or(&0)];
    let mut solver = StaticSolver::new(sys, opts.quasi_static);
    let mut last: Option<(f64, Vec<BodyState>)> = None;
    let mut before: Option<(f64, Vec<BodyState>)> = None;
    // the time from which a quasi-static squat starts when it settled dynamically first
    let mut settled_from: Option<f64> = None;
    let eval_options = match opts.solver {
        SquatSolver::Dynamic => EvalOptions::DYNAMIC,
        SquatSolver::QuasiStatic => opts.quasi_static.eval_options(0.0),
    };
    let controller = model
        .controller(&s.controller)
        .ok_or_else(|| Error::InvalidParameter {
            name: "scenario.controller".into(),
            message: format!("no controller named '{}'", s.controller),
        })?;
    for k in 0..=n {
        let t = k as f64 * s.record_every_s;
        crate::activity::at(crate::activity::Step::TimeS(t));
        let states = match opts.solver {
            SquatSolver::Dynamic => {
                it.advance_to(sys, t, &scenario)?;
                it.evaluate_current(sys, &mut loads, &mut out);
                it.states.clone()
            }
            SquatSolver::QuasiStatic if settled_from.is_some_and(|t0| t < t0) => continue,
            SquatSolver::QuasiStatic => {
                // warm start: the line through the last two solutions (the descent is smooth),
                // or the last one, or the assembly
                let mut states = match (&before, &last) {
                    (Some((t1, s1)), Some((t2, s2))) if t2 > t1 => {
                        let step = sys.difference(s2, s1) * ((t - t2) / (t2 - t1));
                        sys.moved(s2, &step)
                    }
                    (_, Some((_, s2))) => s2.clone(),
                    _ => model.assembly.clone(),
                };
                let prev = last
                    .as_ref()
                    .filter(|(t0, _)| t > *t0)
                    .map(|(t0, s)| Previous {
                        states: s,
                        dt: t - t0,
                    });
                let at = format!("t = {t:.3} s");
                if last.is_none() {
                    // from the assembly: as the passive flexion's first solve, more iterations
                    solver.options.max_iterations = 4 * opts.quasi_static.max_iterations;
                }
                let solved = solver.solve(sys, &mut states, prev, t, (&scenario, &at));
                solver.options.max_iterations = opts.quasi_static.max_iterations;
                if let Err(e) = solved {
                    // where Newton finds no equilibrium from the assembly (an insert's lip in
                    // its overlap), the leg settles dynamically until the descent starts and
                    // the quasi-static rows begin there
                    let t0 = controller.setpoint.t0;
                    if !(last.is_none() && settled_from.is_none() && t < t0) {
                        return Err(e);
                    }
                    it.advance_to(sys, t0, &scenario)?;
                    let mut rest = it.states.clone();
                    for (b, st) in sys.bodies.iter().zip(rest.iter_mut()) {
                        if b.dof.is_some() {
                            st.v = crate::math::Vec3::zeros();
                            st.w = crate::math::Vec3::zeros();
                        }
                    }
                    settled_from = Some(t0);
                    last = Some((t0, rest));
                    continue;
                }
                out.copy_from_slice(&solver.outputs);
                before = last.replace((t, states.clone()));
                states
            }
        };
        let ctx = model.context(&states);
        let sensor = &controller.sensor;
        let height = sensor.axis.dot(&ctx.point(&sensor.point).0);
        let setpoint = controller.setpoint.at(t).0;
        for (i, f) in sys.forces.iter().enumerate() {
            let o = sys.output_offsets[i];
            if let Some(why) = f.limit_violation(&out[o..sys.output_offsets[i + 1]]) {
                return Err(Error::OutOfRange {
                    scenario,
                    at: format!("t = {t:.3} s"),
                    what: why,
                });
            }
        }
        let (row, flexion) = layout.row(model, s, (t, &states, &out), (height, setpoint));
        // the quadriceps at their most for longer than 0.1 s: the leg cannot be held
        let c = layout.controller;
        let at_top = out[c + 2] != 0.0 && out[c + 1] > 0.5 * controller.pid.f_max_n;
        top_since = match (at_top, top_since) {
            (true, None) => Some(t),
            (true, since) => since,
            (false, _) => None,
        };
        if let Some(since) = top_since.filter(|since| t - since > 0.1) {
            return Err(Error::OutOfRange {
                scenario,
                at: format!("t = {t:.3} s"),
                what: format!(
                    "controller '{}' has asked more than its F_max ({:.0} N for its reference cross-section; the muscles {}) since {since:.3} s, {:.1} mm from its setpoint: the leg cannot follow it (stronger muscles, a slower or shorter descent)",
                    s.controller,
                    controller.pid.f_max_n,
                    layout
                        .muscles
                        .iter()
                        .map(|(n, o)| format!("{} {:.0} N", n.trim_end_matches("_N"), out[*o]))
                        .collect::<Vec<_>>()
                        .join(", "),
                    out[c]
                ),
            });
        }
        record.rows.push(row);
        if flexion >= next_map {
            degree_rows.push(record.rows.len() - 1);
            pressure_maps(
                model,
                (&states, eval_options.at(t)),
                flexion,
                &mut pressures,
            );
            next_map = flexion.floor() + 1.0;
        }
        if flexion >= s.stop_flexion_deg {
            break;
        }
    }
    // the tibiofemoral force filtered (zero phase), where the run is long enough
    let (ti, fi) = (
        record.index("tf_force_N").unwrap_or(0),
        record.index("tf_force_filt_N").unwrap_or(0),
    );
    let tf: Vec<f64> = record.rows.iter().map(|r| r[ti].unwrap_or(0.0)).collect();
    if let Ok(f) = Butterworth2::low_pass(5.0, 1.0 / s.record_every_s) {
        if let Ok(y) = f.filtfilt(&tf) {
            for (r, v) in record.rows.iter_mut().zip(y) {
                r[fi] = Some(v);
            }
        }
    }
    Ok(Squat {
        record,
        pressures,
        degree_rows,
    })
}
