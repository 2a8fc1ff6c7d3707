//! Spec → validated → built: the order in which a model file's sections become a
//! [`Model`], and what the sections share while they are built (the file's body names, the
//! welded rigid bodies, the force elements' names).
//!
//! Adding a force element kind: its law in a file under `force/`, its spec in [`super::spec`],
//! a file here under `model/` that validates the spec and pushes the element into
//! [`Forces`], and one line in [`build`] that calls it.

use super::validate::Ctx;
use super::{
    bodies, bushings, catalogue, contacts, frames, implant, joints, ligaments, mirror, muscles,
};
use super::{spec::ModelSpec, spec::PointSpec, Model, Part, Variation};
use crate::error::Result;
use crate::force::gravity::Gravity;
use crate::force::{Attachment, ForceElement};
use crate::math::Vec3;
use crate::mech::{Body, BodyId, BodyState, System};
use crate::units;
use std::collections::HashMap;
use toml::Spanned;

/// What every section's builder reads: the file and its spec, and the file's body names.
pub(super) struct Builder<'a> {
    /// The file.
    pub ctx: &'a Ctx<'a>,
    /// Its parsed form.
    pub spec: &'a ModelSpec,
    /// File body name → its index in `spec.body`.
    pub names: HashMap<String, usize>,
}

impl Builder<'_> {
    /// The index (in `spec.body`) of the body that `s` names, or an error listing the file's
    /// bodies.
    pub fn lookup(&self, s: &Spanned<String>, field: &str) -> Result<usize> {
        self.names.get(s.get_ref()).copied().ok_or_else(|| {
            let mut known: Vec<&str> = self.names.keys().map(|k| k.as_str()).collect();
            known.sort();
            self.ctx.err(
                s.span(),
                field,
                format!(
                    "unknown body '{}': the file defines {}",
                    s.get_ref(),
                    known.join(", ")
                ),
            )
        })
    }
}

/// The file's bodies welded into rigid bodies, the ground last.
pub(super) struct Assembly {
    /// Per file body (in `spec.body`'s order): its rigid body and place in it.
    pub parts: Vec<Part>,
    /// The rigid bodies (welded composites), then the ground.
    pub bodies: Vec<Body>,
    /// Their states at assembly.
    pub states: Vec<BodyState>,
    /// The ground's index.
    pub ground: BodyId,
    /// Per rigid body but the ground: the file body at its root.
    pub roots: Vec<usize>,
}

impl Assembly {
    /// The rigid body that `s` names (a file body's, or `ground`).
    pub fn body_of(&self, b: &Builder, s: &Spanned<String>, field: &str) -> Result<BodyId> {
        if s.get_ref() == "ground" {
            return Ok(self.ground);
        }
        Ok(self.parts[b.lookup(s, field)?].body)
    }

    /// The point of a `{ body, point_mm }` entry, fixed in its rigid body.
    pub fn attach(&self, b: &Builder, p: &PointSpec, field: &str) -> Result<Attachment> {
        let i = b.lookup(&p.body, &format!("{field}.body"))?;
        let y = b.ctx.v3(&p.point_mm, &format!("{field}.point_mm"))?;
        Ok(Attachment {
            body: self.parts[i].body,
            local: self.parts[i].body_from_part.apply(&units::mm(y)),
        })
    }
}

/// The force elements built so far, and their names (unique across all kinds).
#[derive(Default)]
pub(super) struct Forces {
    /// The elements, in the system's order.
    pub list: Vec<Box<dyn ForceElement>>,
    names: HashMap<String, ()>,
}

impl Forces {
    /// Refuses a name used by an element before.
    pub fn claim(&mut self, ctx: &Ctx, s: &Spanned<String>, field: &str) -> Result<()> {
        if self.names.insert(s.get_ref().clone(), ()).is_some() {
            return Err(ctx.err(
                s.span(),
                field,
                format!("duplicate force element name '{}'", s.get_ref()),
            ));
        }
        Ok(())
    }
}

/// Builds the model of a parsed file with an implant variation applied: bodies, the implant's
/// placement, welds, rigid bodies, joints, force elements (gravity, ligaments, bushings,
/// contacts), frames and scenario, in that order (each section may refer to what came before).
pub(super) fn build(ctx: &Ctx, spec: ModelSpec, variation: &Variation) -> Result<Model> {
    let spec = if variation.other_side {
        mirror::mirrored(ctx, spec)?
    } else {
        spec
    };
    let catalogue = catalogue::read(ctx, &spec)?;
    let spec = catalogue::apply(ctx, spec, variation, &catalogue)?;
    let (mut raws, names) = bodies::raw_bodies(ctx, &spec)?;
    let b = Builder {
        ctx,
        spec: &spec,
        names,
    };
    let placed = implant::place(&b, &mut raws, variation)?;
    let parent_of = joints::welds(&b, raws.len())?;
    let mut asm = bodies::weld(&b, &raws, &parent_of)?;
    let joints::Joints {
        constraints,
        drives,
    } = joints::joints(&b, &mut asm)?;
    bodies::check_free_masses(&b, &asm)?;
    let mut forces = Forces::default();
    if let Some(g) = &spec.world.gravity_m_s2 {
        let g = ctx.v3(g, "world.gravity_m_s2")?;
        forces.list.push(Box::new(Gravity { g: Vec3::from(g) }));
    }
    let l0_lines = ligaments::add(&b, &asm, &mut forces)?;
    bushings::add(&b, &asm, &mut forces)?;
    contacts::add(&b, &asm, &mut forces)?;
    let contact_sides = contacts::sides(&b)?;
    let controllers = muscles::add(&b, &asm, &mut forces)?;
    let frames = frames::frames(&b, &asm, &drives)?;
    let Assembly {
        parts,
        bodies,
        states: mut assembly,
        ..
    } = asm;
    let system = System::new(bodies, forces.list, constraints);
    system.prescribe(&mut assembly, 0.0);
    Ok(Model {
        catalogue,
        l0_lines,
        variation: *variation,
        tray_normal: placed.tray_normal,
        implant_tray: placed.tray,
        text: ctx.text.to_string(),
        name: spec.model.name.clone(),
        source: ctx.file.to_string(),
        source_hash: super::text_hash(ctx.text),
        side: frames.side,
        system,
        assembly,
        parts,
        contact_sides,
        drives,
        femur_frame: frames.femur,
        tibia_frame: frames.tibia,
        squat: frames.squat,
        controllers,
        scenario: spec.scenario.clone(),
    })
}
