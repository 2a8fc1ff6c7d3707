//! The `[model]` section's anatomical frames and side, and the `[scenario]` section's
//! settings (checked here, run by [`crate::scenario::passive_flexion`]).

use super::build::{Assembly, Builder};
use super::spec::ScenarioSpec;
use super::DrivenJoint;
use crate::error::{Error, Result};
use crate::mech::{BodyId, Pose};
use crate::scenario::passive_flexion;
use toml::Spanned;

/// The femoral and tibial frames (rigid body, and the frame in its centre-of-mass frame) and
/// the knee's side.
pub(super) struct Frames {
    pub femur: (BodyId, Pose),
    pub tibia: (BodyId, Pose),
    /// `left` or `right`.
    pub side: String,
    /// A squat's settings (`[scenario] kind = "squat"`).
    pub squat: Option<super::squat::SquatSettings>,
}

/// The frames and side, and the scenario's settings checked against the `drives`.
pub(super) fn frames(b: &Builder, asm: &Assembly, drives: &[DrivenJoint]) -> Result<Frames> {
    let (ctx, spec) = (b.ctx, b.spec);
    let frame = |s: &Spanned<String>, field: &str| -> Result<(BodyId, Pose)> {
        let i = b.lookup(s, field)?;
        Ok((asm.parts[i].body, asm.parts[i].body_from_part))
    };
    let femur_frame = frame(&spec.model.femur_frame, "model.femur_frame")?;
    let tibia_frame = frame(&spec.model.tibia_frame, "model.tibia_frame")?;
    let side = spec.model.side.get_ref().clone();
    if side != "left" && side != "right" {
        return Err(ctx.err(
            spec.model.side.span(),
            "model.side",
            format!("expected 'left' or 'right', found '{side}'"),
        ));
    }
    let mut squat = None;
    if let Some(s) = &spec.scenario {
        match s.kind.get_ref().as_str() {
            "passive_flexion" => passive(b, s, drives)?,
            "squat" => squat = Some(super::squat::settings(b, asm, s)?),
            other => {
                return Err(ctx.err(
                    s.kind.span(),
                    "scenario.kind",
                    format!("expected 'passive_flexion' or 'squat', found '{other}'"),
                ))
            }
        }
    }
    Ok(Frames {
        femur: femur_frame,
        tibia: tibia_frame,
        side,
        squat,
    })
}

/// A passive flexion's `[scenario]`: its driven joint and a range of angles.
fn passive(b: &Builder, s: &ScenarioSpec, drives: &[DrivenJoint]) -> Result<()> {
    let ctx = b.ctx;
    let need = |name: &str| {
        ctx.err(
            s.kind.span(),
            &format!("scenario.{name}"),
            format!("a passive flexion needs {name}"),
        )
    };
    let drive_joint = s.drive_joint.as_ref().ok_or_else(|| need("drive_joint"))?;
    if !drives.iter().any(|d| &d.name == drive_joint.get_ref()) {
        return Err(ctx.err(
            drive_joint.span(),
            "scenario.drive_joint",
            format!("no driven revolute joint named '{}'", drive_joint.get_ref()),
        ));
    }
    let step_s = s.step_deg.as_ref().ok_or_else(|| need("step_deg"))?;
    let start_s = s.start_deg.as_ref().ok_or_else(|| need("start_deg"))?;
    let end_s = s.end_deg.as_ref().ok_or_else(|| need("end_deg"))?;
    let step = ctx.positive(step_s, "scenario.step_deg")?;
    let start = ctx.finite(start_s, "scenario.start_deg")?;
    let end = ctx.finite(end_s, "scenario.end_deg")?;
    if end < start {
        return Err(ctx.err(
            end_s.span(),
            "scenario.end_deg",
            format!("expected an end at or above start_deg ({start}°), found {end}°"),
        ));
    }
    if let Err(Error::InvalidParameter { message, .. }) =
        passive_flexion::row_count(start, end, step)
    {
        return Err(ctx.err(step_s.span(), "scenario.step_deg", message));
    }
    Ok(())
}
