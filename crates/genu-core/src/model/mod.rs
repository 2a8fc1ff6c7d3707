//! Model files: [`spec`] (serde types) → validation (errors with `file:line:col: field:`,
//! `validate.rs`) → a built [`Model`] (`build.rs`, one file per section: bodies, implant,
//! joints, ligaments, bushings, contacts, frames and scenario): the [`System`], its initial
//! state, and the map from the file's bodies (parts) to the welded rigid bodies.
//!
//! Units are the file's (mm, deg, N, s, kg, MPa) and become SI here, once (see [`crate::units`]).

pub mod overrides;
pub mod spec;
pub use squat::{hinge_angle, hinge_distance, SquatSettings};
pub mod variants;

mod bodies;
mod build;
mod bushings;
mod cache;
mod catalogue;
mod contacts;
mod drive;
mod frames;
mod implant;
mod joints;
mod ligaments;
mod mirror;
mod muscles;
mod squat;
mod touch_down;
mod validate;
mod variation;

pub use catalogue::Catalogue;
pub use drive::{Drive, DrivenJoint};
pub use variation::{Lever, Variation};

use crate::error::Result;
use crate::force::EvalContext;
use crate::geometry::bone::{femur_bone, tibia_bone};
use crate::geometry::implant::{ImplantParams, Side};
use crate::geometry::insert_design::InsertDesign;
use crate::geometry::mesh::TriMesh;
use crate::geometry::trochlea::TrochleaSurface;
use crate::math::Vec3;
use crate::mech::{BodyId, BodyState, EvalOptions, Pose, System};
use spec::ScenarioSpec;
use std::ops::Range;
use std::path::Path;
use std::sync::Arc;
use validate::Ctx;

/// A body of the file after welding: which rigid body it is part of, and where.
#[derive(Debug, Clone)]
pub struct Part {
    /// Name in the file.
    pub name: String,
    /// Index of the rigid body in the system.
    pub body: BodyId,
    /// Part frame → rigid body's COM frame.
    pub body_from_part: Pose,
    /// Geometry in the part's frame (m), if any.
    pub mesh: Option<Arc<TriMesh>>,
    /// Whether the geometry is a real shape to show (a `mesh`), not an `ellipsoid_mm` stand-in
    /// for mass.
    pub shown: bool,
}

/// The distance structure of a mesh placed by `pose` (its frame → its body's), the one the
/// mesh contacts measure with: built once per mesh and pose while the mesh lives, and shared
/// (a drawing that measures against a contact's target reuses the contact's).
pub fn placed_sdf(mesh: &Arc<TriMesh>, pose: &Pose) -> Arc<crate::geometry::query::MeshSdf> {
    cache::sdf(mesh, pose)
}

/// What a contact samples: its name (its outputs' prefix, e.g. `medial` for
/// `medial_contact_N`), the file body it samples (an insert) and, for one compartment of a
/// one-piece insert, the plane whose side it keeps (a point and the unit normal towards the
/// side kept, in that body's frame, m).
#[derive(Debug, Clone, PartialEq)]
pub struct ContactSide {
    /// The contact's name.
    pub contact: String,
    /// The sampled body's name in the file.
    pub sampled: String,
    /// The plane of `sampled_side`, if any.
    pub side: Option<(Vec3, Vec3)>,
}

/// A loaded, validated, built model.
pub struct Model {
    /// Name.
    pub name: String,
    /// Where it came from (file path or `<built-in …>`).
    pub source: String,
    /// FNV-1a hash of the file's text.
    pub source_hash: u64,
    /// `left` or `right`.
    pub side: String,
    /// The system.
    pub system: System,
    /// Rigid-body states at assembly.
    pub assembly: Vec<BodyState>,
    /// The file's bodies.
    pub parts: Vec<Part>,
    /// What each contact samples, in the file's order.
    pub contact_sides: Vec<ContactSide>,
    /// Driven joints.
    pub drives: Vec<DrivenJoint>,
    /// Rigid body with the femoral frame, and that frame in its COM frame.
    pub femur_frame: (BodyId, Pose),
    /// Rigid body with the tibial frame, and that frame in its COM frame.
    pub tibia_frame: (BodyId, Pose),
    /// The scenario settings.
    pub scenario: Option<ScenarioSpec>,
    /// A squat's settings, checked (`[scenario] kind = "squat"`).
    pub squat: Option<squat::SquatSettings>,
    /// The controllers by name (each also inside its muscle group among the forces).
    pub controllers: Vec<(String, crate::control::controller::Controller)>,
    /// The implant variation applied.
    pub variation: Variation,
    /// The implant family's catalogue (sizes, insert thicknesses) its `[implant]` lists.
    pub catalogue: Catalogue,
    /// Tray normal (world, at assembly) if the file has an `[implant]` section.
    pub tray_normal: Option<Vec3>,
    /// The file's text (for writing a tuned copy).
    pub text: String,
    /// Name of the tray body (for the touch-down assembly).
    pub implant_tray: String,
    /// Per ligament: its name and the byte range of the file line that sets its zero-load
    /// length (`zero_load_length_mm` or `reference_strain`), for writing a tuned copy.
    pub l0_lines: Vec<(String, Range<usize>)>,
}

impl Model {
    /// The same model with `force` added after its own elements (a scenario's applied load:
    /// the stress test's moment); the existing elements keep their output offsets.
    pub fn with_force(mut self, force: Box<dyn crate::force::ForceElement>) -> Model {
        let empty = crate::mech::System::new(Vec::new(), Vec::new(), Vec::new());
        let sys = std::mem::replace(&mut self.system, empty);
        let mut forces = sys.forces;
        forces.push(force);
        self.system = crate::mech::System::new(sys.bodies, forces, sys.constraints);
        self
    }
}

impl Model {
    /// The model file's text with every ligament's zero-load length set explicitly
    /// (`zero_load_length_mm = …`, 6 decimals) from this model's current values.
    pub fn text_with_zero_load_lengths(&self, comment: &str) -> String {
        let mut out = String::new();
        let mut last = 0;
        for (name, range) in &self.l0_lines {
            let Some(i) = self.system.force_index(name) else {
                continue;
            };
            let Some(l0) = self.system.forces[i].zero_load_length() else {
                continue;
            };
            out.push_str(&self.text[last..range.start]);
            out.push_str(&format!(
                "zero_load_length_mm = {:.6}   # {comment}",
                l0 * 1e3
            ));
            last = range.end;
        }
        out.push_str(&self.text[last..]);
        out
    }
}

impl Model {
    /// Loads a model file.
    pub fn load(path: &Path) -> Result<Model> {
        let text = crate::budget::read_text(path, crate::budget::MAX_MODEL_BYTES, "model file")?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        Self::from_str(&text, &path.display().to_string(), &base)
    }

    /// Loads a model from text; `name` is used in errors, `base` resolves mesh paths.
    pub fn from_str(text: &str, name: &str, base: &Path) -> Result<Model> {
        Self::from_str_with(text, name, base, &Variation::default())
    }

    /// Loads a model with an implant variation applied (needs the file's `[implant]` section
    /// unless the variation is neutral).
    pub fn from_str_with(
        text: &str,
        name: &str,
        base: &Path,
        variation: &Variation,
    ) -> Result<Model> {
        variation.validate()?;
        let ctx = Ctx {
            file: name,
            text,
            base,
        };
        // parsed once per text (a sweep builds every configuration from the same one)
        let spec = cache::spec(text, || {
            let de = toml::Deserializer::parse(text).map_err(|e| ctx.toml_error(&e, ""))?;
            serde_path_to_error::deserialize(de).map_err(|e| {
                let path = e
                    .path()
                    .to_string()
                    .replace(".$__serde_spanned_private_value", "");
                ctx.toml_error(e.inner(), &path)
            })
        })?;
        let mut model = build::build(&ctx, spec, variation)?;
        model.touch_down();
        model.check_finite_at_assembly()?;
        Ok(model)
    }

    /// That the built model's bodies have finite mass properties and its loads and outputs at
    /// the assembly pose are finite: numbers each within the file's bounds can still combine
    /// beyond the floating-point range (an ellipsoid a kilometre across of a heavy material),
    /// and a run would then fail with no hint of why.
    fn check_finite_at_assembly(&self) -> Result<()> {
        let at = format!("model '{}'", self.name);
        let beyond = "a number in the model file is too large or too small for it";
        for b in &self.system.bodies {
            if !(b.mass_kg.is_finite() && b.inertia_kg_m2.iter().all(|x| x.is_finite())) {
                return Err(crate::Error::NonFinite {
                    scenario: at,
                    at: "assembly".into(),
                    body: format!("body '{}'", b.name),
                    what: format!("mass or inertia: {beyond}"),
                });
            }
        }
        let sys = &self.system;
        let mut ws = crate::mech::Workspace::new(sys);
        let mut loads = crate::mech::Loads::new(sys.ndof, true);
        let mut out = vec![0.0; *sys.output_offsets.last().unwrap_or(&0)];
        sys.evaluate(
            &mut ws,
            &self.assembly,
            crate::mech::EvalOptions::DYNAMIC,
            &mut loads,
            &mut out,
        );
        sys.check_finite(&at, "assembly", &self.assembly, &out)?;
        let loads_finite = loads
            .q
            .iter()
            .chain(loads.k.iter())
            .chain(loads.d.iter())
            .all(|x| x.is_finite());
        if !loads_finite {
            return Err(crate::Error::NonFinite {
                scenario: at,
                at: "assembly".into(),
                body: "the loads".into(),
                what: format!("generalised force or its Jacobian: {beyond}"),
            });
        }
        Ok(())
    }

    /// The controller named `name`.
    pub fn controller(&self, name: &str) -> Option<&crate::control::controller::Controller> {
        self.controllers
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, c)| c)
    }

    /// Index of the part named `name`.
    pub fn part(&self, name: &str) -> Option<&Part> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// Evaluation context for states.
    pub fn context<'a>(&'a self, states: &'a [BodyState]) -> EvalContext<'a> {
        EvalContext::new(&self.system.bodies, states, EvalOptions::DYNAMIC)
    }
}

/// Meshes genu generates itself: `builtin:<name>` (the same meshes `genu mesh` writes), one of
/// [`BUILTIN_MESHES`]: the standard implant's parts and bones, and the insert designs' halves
/// and whole inserts (`insert_mp_medial`, `insert_uc`, …; [`crate::geometry::insert_design`]).
pub fn builtin_mesh(name: &str) -> Option<TriMesh> {
    let p = ImplantParams::default();
    Some(match name {
        "femoral_component" => p.femoral_component(),
        "insert_medial" => p.insert_half(Side::Medial),
        "insert_lateral" => p.insert_half(Side::Lateral),
        "tibial_tray" => p.tray(),
        "femur" => femur_bone(&p),
        "tibia" => tibia_bone(&p),
        // the groove over the patella's track, 12 mm either side of its bottom (visual: an
        // open surface; a contact with it as target uses its closed form)
        "trochlea" => TrochleaSurface::default().mesh((-110.0, 10.0), 12e-3, 60, 16),
        // the squat's inserts: scaled ×1.21, 4 mm² articular triangles (ImplantParams::squat)
        "squat_insert_uc_medial" => ImplantParams::squat("uc").insert_half(Side::Medial),
        "squat_insert_uc_lateral" => ImplantParams::squat("uc").insert_half(Side::Lateral),
        "squat_insert_mp_medial" => ImplantParams::squat("mp").insert_half(Side::Medial),
        "squat_insert_mp_lateral" => ImplantParams::squat("mp").insert_half(Side::Lateral),
        _ => {
            let (design, side) = builtin_insert(name)?;
            let p = ImplantParams {
                insert_design: InsertDesign::named(design),
                ..p
            };
            match side {
                Some(side) => p.insert_half(side),
                None => {
                    let mut m = p.insert_half(Side::Medial);
                    m.append(&p.insert_half(Side::Lateral));
                    m
                }
            }
        }
    })
}

/// The built-in meshes' names.
pub const BUILTIN_MESHES: [&str; 17] = [
    "femoral_component",
    "trochlea",
    "insert_medial",
    "insert_lateral",
    "tibial_tray",
    "femur",
    "tibia",
    "insert_mp_medial",
    "insert_mp_lateral",
    "insert_mp",
    "insert_uc_medial",
    "insert_uc_lateral",
    "insert_uc",
    "squat_insert_uc_medial",
    "squat_insert_uc_lateral",
    "squat_insert_mp_medial",
    "squat_insert_mp_lateral",
];

/// A built-in insert's design and half (None: the whole insert) by its mesh name:
/// `insert_medial` → (standard, medial), `insert_mp_lateral` → (mp, lateral), `insert_uc` →
/// (uc, whole); None for any other name.
pub fn builtin_insert(name: &str) -> Option<(&'static str, Option<Side>)> {
    let rest = name.strip_prefix("insert")?;
    let (design, rest) = [("_mp", "mp"), ("_uc", "uc")]
        .iter()
        .find_map(|(prefix, d)| rest.strip_prefix(prefix).map(|r| (*d, r)))
        .unwrap_or(("standard", rest));
    let side = match rest {
        "_medial" => Some(Side::Medial),
        "_lateral" => Some(Side::Lateral),
        "" if design != "standard" => None,
        _ => return None,
    };
    Some((design, side))
}

/// FNV-1a hash of a model file's text (its sidecar's `fnv1a64`, a plan's `model_fnv1a64`).
pub fn text_hash(text: &str) -> u64 {
    text.bytes().fold(0xcbf29ce484222325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x100000001b3)
    })
}
