//! The varus/valgus stress test (the clinical laxity exam): at each flexion angle the knee's
//! passive flexion is solved with a coronal moment on the tibia about its anteroposterior axis
//! — positive a varus moment (the tibia's distal end pushed medially; the lateral side opens),
//! negative valgus — and compared with the same flexion without it. Per angle and moment:
//! the coronal opening (the change of the Grood–Suntay varus angle, deg, positive varus) and
//! each compartment's opening (mm): its separation between the femoral component and the
//! insert, the contact's clearance, 0 where it stays loaded.
//!
//! The moment is applied over the whole flexion from the first angle (a quasi-static path:
//! the same equilibria as applying it at each angle alone); the angles are the model's driver
//! angles (its range starts at 5°, the clinical exam's 0°).

use crate::analysis::jcs::grood_suntay;
use crate::error::{Error, Result};
use crate::force::body_force::BodyForce;
use crate::force::{Category, EvalContext};
use crate::mech::{BodyState, EvalOptions, Workspace};
use crate::model::Model;
use crate::scenario::passive_flexion::{self, FlexionOptions, Observer, Solver};
use std::cell::RefCell;

/// The test's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct StressOptions {
    /// Driver angles (deg), within the model's flexion range.
    pub flexions_deg: Vec<f64>,
    /// The moment's size (N·m, > 0): each angle is tested at +M (varus) and −M (valgus).
    pub moment_nm: f64,
}

impl Default for StressOptions {
    /// ±10 N·m at 5°, 30°, 60° and 90° (the exam's 0° is the model's first angle, 5°).
    fn default() -> Self {
        StressOptions {
            flexions_deg: vec![5.0, 30.0, 60.0, 90.0],
            moment_nm: 10.0,
        }
    }
}

/// One angle and moment of the test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StressRow {
    /// Driver angle (deg).
    pub flexion_deg: f64,
    /// The moment (N·m; positive varus).
    pub moment_nm: f64,
    /// The coronal opening: varus angle under the moment less without it (deg).
    pub opening_deg: f64,
    /// The medial compartment's separation (mm; 0 in contact).
    pub medial_opening_mm: f64,
    /// The lateral compartment's separation (mm; 0 in contact).
    pub lateral_opening_mm: f64,
}

/// What one flexion records at the angles asked for (`None`: at every angle): (driver, varus
/// deg, medial and lateral clearance m).
pub(crate) struct AtAngles<'a> {
    pub model: &'a Model,
    pub angles: Option<&'a [f64]>,
    pub contacts: (usize, usize),
    pub rows: RefCell<Vec<(f64, f64, f64, f64)>>,
    pub workspace: RefCell<Workspace>,
}

impl<'a> AtAngles<'a> {
    /// The recorder for `model`'s compartments `contacts` at `angles`.
    pub fn new(model: &'a Model, angles: Option<&'a [f64]>, contacts: (usize, usize)) -> Self {
        AtAngles {
            model,
            angles,
            contacts,
            rows: RefCell::new(Vec::new()),
            workspace: RefCell::new(Workspace::new(&model.system)),
        }
    }
}

impl Observer for AtAngles<'_> {
    fn solved(&self, driver_deg: f64, states: &[BodyState]) {
        if let Some(angles) = self.angles {
            if !angles.iter().any(|a| (a - driver_deg).abs() < 1e-9) {
                return;
            }
        }
        let m = self.model;
        let frame = |(b, p): (crate::mech::BodyId, crate::mech::Pose)| {
            states[b].world_from_body.compose(&p)
        };
        let j = grood_suntay(
            &frame(m.femur_frame),
            &frame(m.tibia_frame),
            m.side == "left",
        );
        let ctx = EvalContext::new(&m.system.bodies, states, EvalOptions::QUASI_STATIC);
        let mut ws = self.workspace.borrow_mut();
        let mut clear = |i: usize| {
            m.system.forces[i]
                .clearance(&ctx, ws.scratch(i), f64::INFINITY)
                .unwrap_or(f64::NAN)
        };
        let (med, lat) = (clear(self.contacts.0), clear(self.contacts.1));
        self.rows
            .borrow_mut()
            .push((driver_deg, j.varus_deg, med, lat));
    }
}

/// The force indices of the medial and lateral compartment contacts (by name).
pub(crate) fn compartments(model: &Model) -> Result<(usize, usize)> {
    let find = |side: &str| {
        model
            .system
            .forces
            .iter()
            .position(|f| f.category() == Category::Contact && f.name().contains(side))
    };
    match (find("medial"), find("lateral")) {
        (Some(m), Some(l)) => {
            // the openings are the contacts' clearances: a contact that does not measure one
            // (a sphere's) would read as closed at every load
            let ctx = EvalContext::new(&model.system.bodies, &model.assembly, EvalOptions::QUASI_STATIC);
            let mut ws = Workspace::new(&model.system);
            for i in [m, l] {
                let f = &model.system.forces[i];
                if f.clearance(&ctx, ws.scratch(i), f64::INFINITY).is_none() {
                    return Err(Error::InvalidParameter {
                        name: "compartments".into(),
                        message: format!(
                            "contact '{}' of model '{}' does not measure its clearance (a sphere contact): the gaps and openings need a compartment contact on the hertz (sampled or analytic) or foundation law",
                            f.name(),
                            model.name
                        ),
                    });
                }
            }
            Ok((m, l))
        }
        _ => Err(Error::InvalidParameter {
            name: "stress test".into(),
            message: format!(
                "model '{}' needs a contact named with 'medial' and one with 'lateral' (its compartments) for the per-side openings",
                model.name
            ),
        }),
    }
}

/// The stress test of the model `build` makes (a configured model; called once per load
/// case: unloaded, +M, −M).
pub fn run(build: &dyn Fn() -> Result<Model>, opts: &StressOptions) -> Result<Vec<StressRow>> {
    if !(opts.moment_nm.is_finite() && opts.moment_nm > 0.0 && opts.moment_nm <= 100.0) {
        return Err(Error::InvalidParameter {
            name: "moment_nm".into(),
            message: format!(
                "expected a moment above 0 and at most 100 N·m, got {}",
                opts.moment_nm
            ),
        });
    }
    let probe = build()?;
    let flex = FlexionOptions::from_model(&probe, Solver::QuasiStatic);
    let (lo, hi) = (flex.start_deg, flex.end_deg);
    for &a in &opts.flexions_deg {
        let on_grid = ((a - lo) / flex.step_deg).round() * flex.step_deg + lo;
        if !(a >= lo - 1e-9 && a <= hi + 1e-9 && (on_grid - a).abs() < 1e-9) {
            return Err(Error::InvalidParameter {
                name: "flexions_deg".into(),
                message: format!(
                    "{a}°: expected a driver angle of the model's flexion, {lo}° to {hi}° in steps of {}°",
                    flex.step_deg
                ),
            });
        }
    }
    if opts.flexions_deg.is_empty() {
        return Err(Error::InvalidParameter {
            name: "flexions_deg".into(),
            message: "expected at least one angle".into(),
        });
    }
    let contacts = compartments(&probe)?;
    let top = opts.flexions_deg.iter().cloned().fold(lo, f64::max);
    // the tibia's anteroposterior axis in its body frame; varus turns the distal tibia
    // medially: about −x for a left knee (z medial), +x for a right one
    let (tibia, body_from_frame) = probe.tibia_frame;
    let sign = if probe.side == "left" { -1.0 } else { 1.0 };
    let axis = sign * (body_from_frame.r * crate::math::Vec3::x());
    let mut runs = Vec::new();
    let mut unloaded = Some(probe);
    for moment in [0.0, opts.moment_nm, -opts.moment_nm] {
        let mut model = match unloaded.take() {
            Some(m) => m,
            None => build()?,
        };
        if moment != 0.0 {
            model = model.with_force(Box::new(BodyForce {
                name: "stress_moment".into(),
                body: tibia,
                axis,
                point: crate::math::Vec3::zeros(),
                force_n: 0.0,
                moment_nm: moment,
            }));
        }
        let mut fo = FlexionOptions::from_model(&model, Solver::QuasiStatic);
        fo.end_deg = top;
        let rec = AtAngles::new(&model, Some(&opts.flexions_deg), contacts);
        passive_flexion::run_with(&model, &fo, None, &rec)
            .into_record()
            .map_err(|e| match moment {
                0.0 => e,
                m => Error::InvalidParameter {
                    name: format!("stress test at {m:+} N·m"),
                    message: e.to_string(),
                },
            })?;
        runs.push((moment, rec.rows.into_inner()));
    }
    let base_rows = &runs[0].1;
    let mut out = Vec::new();
    for &a in &opts.flexions_deg {
        let at = |rows: &[(f64, f64, f64, f64)]| {
            rows.iter()
                .find(|r| (r.0 - a).abs() < 1e-9)
                .copied()
                .expect("the observer records every requested angle")
        };
        let b = at(base_rows);
        for (moment, rows) in &runs[1..] {
            let r = at(rows);
            out.push(StressRow {
                flexion_deg: a,
                moment_nm: *moment,
                opening_deg: r.1 - b.1,
                medial_opening_mm: r.2.max(0.0) * 1e3,
                lateral_opening_mm: r.3.max(0.0) * 1e3,
            });
        }
    }
    Ok(out)
}
