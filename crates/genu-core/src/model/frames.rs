//! The `[model]` section's anatomical frames and side, and the `[scenario]` section's
//! settings (checked here, run by [`crate::scenario::passive_flexion`]).

use super::build::{Assembly, Builder};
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
    if let Some(s) = &spec.scenario {
        if s.kind.get_ref() != "passive_flexion" {
            return Err(ctx.err(
                s.kind.span(),
                "scenario.kind",
                format!("expected 'passive_flexion', found '{}'", s.kind.get_ref()),
            ));
        }
        if !drives.iter().any(|d| &d.name == s.drive_joint.get_ref()) {
            return Err(ctx.err(
                s.drive_joint.span(),
                "scenario.drive_joint",
                format!(
                    "no driven revolute joint named '{}'",
                    s.drive_joint.get_ref()
                ),
            ));
        }
        let step = ctx.positive(&s.step_deg, "scenario.step_deg")?;
        let start = ctx.finite(&s.start_deg, "scenario.start_deg")?;
        let end = ctx.finite(&s.end_deg, "scenario.end_deg")?;
        if end < start {
            return Err(ctx.err(
                s.end_deg.span(),
                "scenario.end_deg",
                format!("expected an end at or above start_deg ({start}°), found {end}°"),
            ));
        }
        if let Err(Error::InvalidParameter { message, .. }) =
            passive_flexion::row_count(start, end, step)
        {
            return Err(ctx.err(s.step_deg.span(), "scenario.step_deg", message));
        }
    }
    Ok(Frames {
        femur: femur_frame,
        tibia: tibia_frame,
        side,
    })
}
