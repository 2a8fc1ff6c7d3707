//! The `[[joint]]` entries: fixed joints weld bodies together ([`welds`]); the others
//! become the system's constraints (spherical, revolute, prismatic, planar, point on line) or, with a
//! `drive`, a revolute whose child's motion is prescribed ([`joints`]).

use super::build::{Assembly, Builder};
use super::spec::{DriveSpec, JointSpec};
use super::{Drive, DrivenJoint};
use crate::budget::MAX_SIMULATED_S;
use crate::error::Result;
use crate::force::Attachment;
use crate::math::Vec3;
use crate::mech::body::PrescribedFn;
use crate::mech::joint::{
    perpendiculars, Constraint, Planar, PointOnLine, Prismatic, Revolute, Spherical,
};
use crate::mech::{BodyId, Motion};
use crate::units;
use std::collections::HashMap;
use std::sync::Arc;

/// Per file body (of `bodies`): the body it is welded to by a fixed joint, if any; every
/// joint's name and type checked.
pub(super) fn welds(b: &Builder, bodies: usize) -> Result<Vec<Option<usize>>> {
    let (ctx, spec) = (b.ctx, b.spec);
    let mut parent_of: Vec<Option<usize>> = vec![None; bodies];
    let mut joint_names: HashMap<String, ()> = HashMap::new();
    for (i, j) in spec.joint.iter().enumerate() {
        let f = |k: &str| format!("joint[{i}].{k}");
        if joint_names.insert(j.name.get_ref().clone(), ()).is_some() {
            return Err(ctx.err(
                j.name.span(),
                &f("name"),
                format!("duplicate joint name '{}'", j.name.get_ref()),
            ));
        }
        match j.kind.get_ref().as_str() {
        "fixed" => {
            let p = b.lookup(&j.parent, &f("parent"))?;
            let c = b.lookup(&j.child, &f("child"))?;
            if parent_of[c].is_some() || p == c {
                return Err(ctx.err(j.child.span(), &f("child"), format!("body '{}' is already welded to another body", j.child.get_ref())));
            }
            parent_of[c] = Some(p);
        }
        "revolute" | "spherical" | "prismatic" | "planar" | "point_on_line" => {}
        other => return Err(ctx.err(j.kind.span(), &f("type"), format!("expected 'fixed', 'revolute', 'spherical', 'prismatic', 'planar' or 'point_on_line', found '{other}'"))),
    }
    }
    Ok(parent_of)
}

/// The joints that are not welds.
pub(super) struct Joints {
    /// The system's constraints.
    pub constraints: Vec<Box<dyn Constraint>>,
    /// The driven revolutes.
    pub drives: Vec<DrivenJoint>,
}

/// The joints that are not welds: the constraints, and the driven revolutes (their child's
/// motion made prescribed in `asm`).
pub(super) fn joints(b: &Builder, asm: &mut Assembly) -> Result<Joints> {
    let mut constraints: Vec<Box<dyn Constraint>> = Vec::new();
    let mut drives = Vec::new();
    for (i, j) in b.spec.joint.iter().enumerate() {
        if j.kind.get_ref() != "fixed" {
            joint(b, asm, i, j, &mut constraints, &mut drives)?;
        }
    }
    Ok(Joints {
        constraints,
        drives,
    })
}

/// `joint[i]` (not a weld): a constraint, or a drive.
fn joint(
    b: &Builder,
    asm: &mut Assembly,
    i: usize,
    j: &JointSpec,
    constraints: &mut Vec<Box<dyn Constraint>>,
    drives: &mut Vec<DrivenJoint>,
) -> Result<()> {
    let ctx = b.ctx;
    let kind = j.kind.get_ref().as_str();
    let f = |k: &str| format!("joint[{i}].{k}");
    let p = asm.body_of(b, &j.parent, &f("parent"))?;
    let c = asm.body_of(b, &j.child, &f("child"))?;
    if p == c {
        return Err(ctx.err(j.child.span(), &f("child"), format!("parent '{}' and child '{}' are one rigid body (the same body, or welded by fixed joints): a {kind} joint needs two", j.parent.get_ref(), j.child.get_ref())));
    }
    let origin = units::mm(ctx.v3(
        j.origin_mm.as_ref().ok_or_else(|| {
            ctx.err(
                j.name.span(),
                &f("origin_mm"),
                format!("a {kind} joint needs origin_mm"),
            )
        })?,
        &f("origin_mm"),
    )?);
    let on_parent = Attachment {
        body: p,
        local: asm.states[p].world_from_body.inverse_apply(&origin),
    };
    let on_child = Attachment {
        body: c,
        local: asm.states[c].world_from_body.inverse_apply(&origin),
    };
    if kind != "revolute" {
        if let Some(d) = &j.drive {
            return Err(ctx.err(
                d.profile.span(),
                &format!("joint[{i}].drive"),
                format!("only a revolute joint can be driven, this one is {kind}"),
            ));
        }
    }
    if kind == "spherical" {
        if let Some(a) = &j.axis {
            return Err(ctx.err(a.span(), &f("axis"), "a spherical joint has no axis"));
        }
        constraints.push(Box::new(Spherical {
            name: j.name.get_ref().clone(),
            on_parent,
            on_child,
        }));
        return Ok(());
    }
    let what = match kind {
        "planar" => "the plane's normal",
        "point_on_line" => "the line's direction",
        _ => "an axis",
    };
    let axis_v = j.axis.as_ref().ok_or_else(|| {
        ctx.err(
            j.name.span(),
            &f("axis"),
            format!("a {kind} joint needs {what} (axis)"),
        )
    })?;
    let a = ctx.v3(axis_v, &f("axis"))?;
    let axis = Vec3::new(a[0], a[1], a[2]);
    if axis.norm() < 1e-12 {
        return Err(ctx.err(axis_v.span(), &f("axis"), "expected a non-zero axis"));
    }
    let axis = axis.normalize();
    if let Some(d) = &j.drive {
        let line = JointLine {
            parent: p,
            child: c,
            origin,
            axis,
        };
        let dj = drive(b, asm, i, j, d, line)?;
        let djc = dj.clone();
        let f: PrescribedFn = Arc::new(move |t| {
            let (a, r) = djc.drive.at(t);
            djc.state_at_angle(a, r)
        });
        asm.bodies[c].motion = Motion::Prescribed(f);
        drives.push(dj);
    } else {
        let [perp, perp2] = perpendiculars(&axis);
        let (rp, rc) = (
            asm.states[p].world_from_body.r.transpose(),
            asm.states[c].world_from_body.r.transpose(),
        );
        let name = j.name.get_ref().clone();
        constraints.push(match kind {
            "revolute" => Box::new(Revolute {
                name,
                on_parent,
                on_child,
                axis_parent: rp * axis,
                perp_child: [rc * perp, rc * perp2],
            }),
            "planar" => Box::new(Planar {
                name,
                on_parent,
                on_child,
                normal_parent: rp * axis,
                perp_child: [rc * perp, rc * perp2],
            }),
            "point_on_line" => Box::new(PointOnLine {
                name,
                on_parent,
                on_child,
                perp_parent: [rp * perp, rp * perp2],
            }),
            _ => Box::new(Prismatic {
                name,
                on_parent,
                on_child,
                triad_parent: [rp * axis, rp * perp, rp * perp2],
                triad_child: [rc * axis, rc * perp, rc * perp2],
            }),
        });
    }
    Ok(())
}

/// A joint's rigid bodies and its line: parent, child, origin (m, world) and unit axis.
struct JointLine {
    parent: BodyId,
    child: BodyId,
    origin: Vec3,
    axis: Vec3,
}

/// `joint[i]`'s drive `d`: a quintic profile turning the child about the joint's line, its
/// parent fixed.
fn drive(
    b: &Builder,
    asm: &Assembly,
    i: usize,
    j: &JointSpec,
    d: &DriveSpec,
    line: JointLine,
) -> Result<DrivenJoint> {
    let ctx = b.ctx;
    let JointLine {
        parent: p,
        child: c,
        origin,
        axis,
    } = line;
    let f = |k: &str| format!("joint[{i}].{k}");
    if d.profile.get_ref() != "quintic" {
        return Err(ctx.err(
            d.profile.span(),
            &format!("joint[{i}].drive.profile"),
            format!("expected 'quintic', found '{}'", d.profile.get_ref()),
        ));
    }
    if !matches!(asm.bodies[p].motion, Motion::Fixed) {
        return Err(ctx.err(
            j.parent.span(),
            &f("parent"),
            "a driven revolute needs a fixed parent (ground or a fixed body)",
        ));
    }
    let t0 = ctx.non_negative(&d.start_s, &format!("joint[{i}].drive.start_s"))?;
    let t1 = ctx.finite(&d.end_s, &format!("joint[{i}].drive.end_s"))?;
    if t1 <= t0 {
        return Err(ctx.err(
            d.end_s.span(),
            &format!("joint[{i}].drive.end_s"),
            format!("expected a time after start_s ({t0} s), found {t1} s"),
        ));
    }
    if t1 > MAX_SIMULATED_S {
        return Err(ctx.err(
            d.end_s.span(),
            &format!("joint[{i}].drive.end_s"),
            format!(
                "{t1:e} s is more simulated time than a run may have (at most {MAX_SIMULATED_S} s)"
            ),
        ));
    }
    let drive = Drive {
        from: units::deg(ctx.finite(&d.from_deg, &format!("joint[{i}].drive.from_deg"))?),
        to: units::deg(ctx.finite(&d.to_deg, &format!("joint[{i}].drive.to_deg"))?),
        t0,
        t1,
    };
    let dj = DrivenJoint {
        name: j.name.get_ref().clone(),
        body: c,
        origin,
        axis,
        drive,
        assembly: asm.states[c].world_from_body,
    };
    Ok(dj)
}
