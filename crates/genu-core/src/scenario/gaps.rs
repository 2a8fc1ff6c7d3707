//! Flexion gaps under distraction, as tensioners and robotic gap balancing measure them: the
//! knee's quasi-static flexion with each compartment pushed apart by a force along the tibial
//! axis (default 100 N a compartment), at a fixed point of the tibial cut — its tensioner's
//! paddle: the compartment's mean contact point of the same flexion without distraction, on
//! the tray's top (the tibia frame's y = 0). The insert stays in place: per angle, each
//! compartment's gap is its contact's clearance, the shortest distance between the femoral
//! component and the insert — the opening the distraction adds to the insert's thickness, 0
//! where it does not open the compartment (the ligaments hold it loaded). The summary reads
//! the extension gap (the mean over 5–10°) and the flexion gap (90°).

use crate::error::{Error, Result};
use crate::force::body_force::BodyForce;
use crate::math::Vec3;
use crate::model::Model;
use crate::scenario::passive_flexion::{self, FlexionOptions, Solver};
use crate::scenario::stress::{compartments, AtAngles};

/// A medial and a lateral gap (mm), where the run has the angle.
pub type SideGaps = Option<(f64, f64)>;

/// One angle's gaps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GapRow {
    /// Driver angle (deg).
    pub driver_deg: f64,
    /// The medial compartment's gap (mm; 0 while loaded).
    pub medial_gap_mm: f64,
    /// The lateral compartment's gap (mm; 0 while loaded).
    pub lateral_gap_mm: f64,
}

/// A gap measurement: its rows and the paddles' points (tibia frame, mm: x anterior, z the
/// frame's).
#[derive(Debug, Clone, PartialEq)]
pub struct Gaps {
    /// One row per driver angle of the model's flexion.
    pub rows: Vec<GapRow>,
    /// The medial and lateral paddles' points (tibia frame, mm).
    pub paddles_mm: [Vec3; 2],
    /// The force on each compartment (N).
    pub distraction_n: f64,
}

impl Gaps {
    /// The extension gaps (medial, lateral; mean over driver 5–10°) and the flexion gaps
    /// (at 90°), mm; None where the run has no such angle.
    pub fn summary(&self) -> (SideGaps, SideGaps) {
        let ext: Vec<&GapRow> = self
            .rows
            .iter()
            .filter(|r| (5.0 - 1e-9..=10.0 + 1e-9).contains(&r.driver_deg))
            .collect();
        let mean =
            |f: &dyn Fn(&GapRow) -> f64| ext.iter().map(|r| f(r)).sum::<f64>() / ext.len() as f64;
        let extension =
            (!ext.is_empty()).then(|| (mean(&|r| r.medial_gap_mm), mean(&|r| r.lateral_gap_mm)));
        let flexion = self
            .rows
            .iter()
            .find(|r| (r.driver_deg - 90.0).abs() < 1e-9)
            .map(|r| (r.medial_gap_mm, r.lateral_gap_mm));
        (extension, flexion)
    }
}

/// The gaps of the model `build` makes (a configured model) under `distraction_n` a
/// compartment (N, above 0, at most 1000).
pub fn run(build: &dyn Fn() -> Result<Model>, distraction_n: f64) -> Result<Gaps> {
    if !(distraction_n.is_finite() && distraction_n > 0.0 && distraction_n <= 1000.0) {
        return Err(Error::InvalidParameter {
            name: "distraction_n".into(),
            message: format!(
                "expected a force above 0 and at most 1000 N a compartment, got {distraction_n}"
            ),
        });
    }
    // the paddles: each compartment's mean contact point without distraction
    let model = build()?;
    let contacts = compartments(&model)?;
    let opts = FlexionOptions::from_model(&model, Solver::QuasiStatic);
    let plain = passive_flexion::run(&model, &opts)?;
    let paddle = |contact: usize| -> Result<Vec3> {
        let n = model.system.forces[contact].name().to_string();
        let (ap, ml) = (
            plain.values(&format!("{n}_ap_mm")).unwrap_or_default(),
            plain.values(&format!("{n}_ml_mm")).unwrap_or_default(),
        );
        let ap_col = plain.index(&format!("{n}_ap_mm"));
        let loaded = ap_col
            .map(|c| plain.rows.iter().filter(|r| r[c].is_some()).count())
            .unwrap_or(0);
        if loaded == 0 {
            return Err(Error::InvalidParameter {
                name: "gaps".into(),
                message: format!("contact '{n}' carries no load over the flexion: there is no compartment to place its paddle in"),
            });
        }
        let mean = |v: &[f64]| v.iter().filter(|x| x.is_finite()).sum::<f64>() / loaded as f64;
        let side = if model.side == "left" { 1.0 } else { -1.0 };
        Ok(Vec3::new(mean(&ap), 0.0, side * mean(&ml)))
    };
    let paddles_mm = [paddle(contacts.0)?, paddle(contacts.1)?];
    // the distracted flexion: each paddle pushes the tibia distally along its own axis
    let (tibia, body_from_frame) = model.tibia_frame;
    let axis = body_from_frame.r * -Vec3::y();
    let mut distracted = model;
    for (p, side) in paddles_mm.iter().zip(["medial", "lateral"]) {
        distracted = distracted.with_force(Box::new(BodyForce {
            name: format!("distraction_{side}"),
            body: tibia,
            axis,
            point: body_from_frame.apply(&(p * 1e-3)),
            force_n: distraction_n,
            moment_nm: 0.0,
        }));
    }
    let rec = AtAngles::new(&distracted, None, contacts);
    passive_flexion::run_with(&distracted, &opts, None, &rec)
        .into_record()
        .map_err(|e| Error::InvalidParameter {
            name: format!("gaps under {distraction_n} N a compartment"),
            message: e.to_string(),
        })?;
    let rows = rec
        .rows
        .into_inner()
        .into_iter()
        .map(|(a, _, m, l)| GapRow {
            driver_deg: a,
            medial_gap_mm: m.max(0.0) * 1e3,
            lateral_gap_mm: l.max(0.0) * 1e3,
        })
        .collect();
    Ok(Gaps {
        rows,
        paddles_mm,
        distraction_n,
    })
}
