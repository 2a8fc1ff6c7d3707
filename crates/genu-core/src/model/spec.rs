//! The model file's serde types (TOML). Field names carry their units; see
//! docs/model-format.md for every field. Spans are kept where validation needs to point at a
//! value.

use serde::Deserialize;
use toml::Spanned;

/// A 3-vector with its position in the file.
pub type V3 = Spanned<Triple>;

/// Exactly three numbers (`[x, y, z]`): an array of any other length is an error, where
/// serde's fixed-size arrays took the first three of a longer one and dropped the rest.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Triple(pub [f64; 3]);

impl<'de> Deserialize<'de> for Triple {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Triple, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = Triple;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("an array of three numbers")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Triple, A::Error> {
                let mut v = [0.0; 3];
                for (k, x) in v.iter_mut().enumerate() {
                    *x = seq
                        .next_element()?
                        .ok_or_else(|| serde::de::Error::invalid_length(k, &self))?;
                }
                let mut extra = 0;
                while seq.next_element::<serde::de::IgnoredAny>()?.is_some() {
                    extra += 1;
                }
                if extra > 0 {
                    return Err(serde::de::Error::invalid_length(3 + extra, &self));
                }
                Ok(Triple(v))
            }
        }
        d.deserialize_seq(Visitor)
    }
}

/// The whole file.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// `[model]`: name and conventions.
    pub model: ModelInfo,
    /// `[world]`: gravity.
    #[serde(default)]
    pub world: World,
    /// `[[body]]` entries.
    #[serde(default)]
    pub body: Vec<BodySpec>,
    /// `[[joint]]` entries.
    #[serde(default)]
    pub joint: Vec<JointSpec>,
    /// `[[ligament]]` entries.
    #[serde(default)]
    pub ligament: Vec<LigamentSpec>,
    /// `[[bushing]]` entries.
    #[serde(default)]
    pub bushing: Vec<BushingSpec>,
    /// `[[contact]]` entries.
    #[serde(default)]
    pub contact: Vec<ContactSpec>,
    /// `[[controller]]` entries.
    #[serde(default)]
    pub controller: Vec<ControllerSpec>,
    /// `[[muscle]]` entries.
    #[serde(default)]
    pub muscle: Vec<MuscleSpec>,
    /// `[scenario]`: what to run.
    pub scenario: Option<ScenarioSpec>,
    /// `[implant]`: which bodies implant variations move.
    pub implant: Option<ImplantSpec>,
}

/// `[implant]`: the tibial component's parts and axes, for implant variations.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ImplantSpec {
    /// The tray body.
    pub tray: Spanned<String>,
    /// The insert bodies.
    pub inserts: Vec<Spanned<String>>,
    /// Centre of the tray's top surface (mm, world at assembly).
    pub tray_centre_mm: V3,
    /// Tray normal (world at assembly), pointing proximally.
    pub tray_normal: V3,
    /// Anterior direction (world at assembly).
    pub anterior: V3,
    /// `[implant.femoral]`: the femoral component, for its levers.
    pub femoral: Option<FemoralSpec>,
    /// The implant family's sizes: each size's scale of the parametric implant (the femoral
    /// component and the inserts alike, the tray in its plane), smallest first.
    pub size_scales: Option<Vec<Spanned<f64>>>,
    /// The model's own size in `size_scales` (1-based).
    pub size: Option<Spanned<i64>>,
    /// The model's insert thickness (mm), for the catalogue below.
    pub insert_thickness_mm: Option<Spanned<f64>>,
    /// The insert thicknesses the catalogue lists (mm): the thickness lever takes only these.
    pub insert_thicknesses_mm: Option<Vec<Spanned<f64>>>,
}

/// `[implant.femoral]`: the femoral component's body and axes, for the femoral levers
/// (rotation, flexion, distal and posterior resection).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct FemoralSpec {
    /// The femoral component body.
    pub component: Spanned<String>,
    /// The centre its rotations turn about (mm, world at assembly): the flexion axis's
    /// centre between the condyles.
    pub centre_mm: V3,
    /// The femur's long axis (world at assembly), pointing proximally.
    pub proximal: V3,
    /// The femur's anterior direction (world at assembly).
    pub anterior: V3,
}

/// `[model]`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ModelInfo {
    /// Model name.
    pub name: String,
    /// `left` or `right` (decides which side is medial).
    pub side: Spanned<String>,
    /// Body carrying the femoral reference frame (Grood–Suntay).
    pub femur_frame: Spanned<String>,
    /// Body carrying the tibial reference frame.
    pub tibia_frame: Spanned<String>,
    /// Free text: sources of the coordinates and parameters.
    #[serde(default)]
    pub notes: String,
}

/// `[world]`.
#[derive(Debug, Deserialize, Default, Clone)]
#[serde(deny_unknown_fields)]
pub struct World {
    /// Gravity (m/s²), world axes.
    pub gravity_m_s2: Option<V3>,
}

/// A body (before welding).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// `free` (default) or `fixed`.
    #[serde(default)]
    pub motion: Option<Spanned<String>>,
    /// Mesh file relative to the model file, or `builtin:<name>`.
    pub mesh: Option<Spanned<String>>,
    /// Unit of the mesh file's coordinates: `mm` (default) or `m`.
    pub mesh_unit: Option<Spanned<String>>,
    /// Scale factors of the mesh along its own x, y, z (a built-in implant scaled to the
    /// patient: thesis §3.3, femoral component and inserts ×1.21, tray ×1.14 in its plane).
    pub mesh_scale: Option<V3>,
    /// The mesh mirrored through its own z = 0 plane, its faces re-wound (a part of a left
    /// knee on a right one); default false.
    pub mesh_mirror: Option<Spanned<bool>>,
    /// Ellipsoid semi-axes (mm), instead of a mesh.
    pub ellipsoid_mm: Option<V3>,
    /// Density (kg/m³): mass from the closed geometry.
    pub density_kg_m3: Option<Spanned<f64>>,
    /// Mass (kg): overrides the density; inertia from the geometry scaled to it.
    pub mass_kg: Option<Spanned<f64>>,
    /// Visual only: no mass, no contact (bone shapes whose mass another body carries).
    #[serde(default)]
    pub visual: bool,
    /// Position of the body frame at assembly (mm, world).
    pub position_mm: Option<V3>,
    /// Orientation of the body frame at assembly (deg, rotations about x, y, z).
    pub rotation_deg: Option<V3>,
}

/// A joint.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// `fixed` or `revolute`.
    #[serde(rename = "type")]
    pub kind: Spanned<String>,
    /// Parent body or `ground`.
    pub parent: Spanned<String>,
    /// Child body.
    pub child: Spanned<String>,
    /// Revolute: joint centre (mm, world, at assembly).
    pub origin_mm: Option<V3>,
    /// Revolute: axis (world, at assembly; normalised).
    pub axis: Option<V3>,
    /// Revolute: prescribed angle (makes the child move as a function of time).
    pub drive: Option<DriveSpec>,
}

/// A prescribed joint angle.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct DriveSpec {
    /// `quintic`: zero velocity and acceleration at both ends.
    pub profile: Spanned<String>,
    /// Angle at and before `start_s` (deg, relative to assembly).
    pub from_deg: Spanned<f64>,
    /// Angle at and after `end_s` (deg).
    pub to_deg: Spanned<f64>,
    /// Start time (s).
    pub start_s: Spanned<f64>,
    /// End time (s).
    pub end_s: Spanned<f64>,
}

/// A controller: the height of a body point along an axis held to a setpoint by a PID law
/// whose force its muscles share.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Unique name (the muscle group's).
    pub name: Spanned<String>,
    /// The measured point.
    pub sensor: PointSpec,
    /// The direction the height is measured along (world; normalised), default up `[0, 1, 0]`.
    pub axis: Option<V3>,
    /// The setpoint.
    pub setpoint: SetpointSpec,
    /// K_p (N/mm).
    pub kp_n_per_mm: Spanned<f64>,
    /// K_i (N/(mm·s)).
    pub ki_n_per_mm_s: Spanned<f64>,
    /// K_d (N·s/mm).
    pub kd_n_s_per_mm: Spanned<f64>,
    /// The cross-section the controller's force is for (mm²): F_max = it × 1 MPa, each
    /// muscle's tension the force times its PCSA over this. Default: its muscles' mean.
    pub pcsa_ref_mm2: Option<Spanned<f64>>,
}

/// A controller's setpoint: a quintic move of the measured height from where it is at
/// assembly.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct SetpointSpec {
    /// `quintic`: zero velocity and acceleration at both ends.
    pub profile: Spanned<String>,
    /// The change of the height (mm; negative: down), from the assembly's.
    pub by_mm: Spanned<f64>,
    /// Start time (s).
    pub start_s: Spanned<f64>,
    /// End time (s).
    pub end_s: Spanned<f64>,
}

/// A muscle: a tension actuator along a path, driven by a controller.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct MuscleSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// The controller whose force it shares.
    pub controller: Spanned<String>,
    /// Physiological cross-section (mm²).
    pub pcsa_mm2: Spanned<f64>,
    /// Origin.
    pub origin: PointSpec,
    /// Insertion.
    pub insertion: PointSpec,
    /// Via points in path order.
    #[serde(default)]
    pub via: Vec<PointSpec>,
    /// A segment of the path wrapping over an obstacle fixed to a body.
    pub wrap: Option<WrapSpec>,
}

/// A wrapping obstacle on a body (a cylinder or an ellipsoid), and the path segment that
/// wraps over it.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct WrapSpec {
    /// The body carrying the obstacle.
    pub body: Spanned<String>,
    /// `"cylinder"` (default) or `"ellipsoid"`.
    pub shape: Option<Spanned<String>>,
    /// A cylinder: a point of its axis; an ellipsoid: its centre (mm, the body's own frame).
    pub centre_mm: V3,
    /// A cylinder's axis direction (the body's own frame).
    pub axis: Option<V3>,
    /// A cylinder's radius (mm).
    pub radius_mm: Option<Spanned<f64>>,
    /// A cylinder's side: `"+axis"` or `"-axis"`, the path turns about the axis
    /// (right-handed) or against it from its start to its end.
    pub sense: Option<Spanned<String>>,
    /// An ellipsoid's semi-axes along its frame's x, y, z (mm).
    pub semi_axes_mm: Option<V3>,
    /// An ellipsoid's frame in the body's (deg, as a body's `rotation_deg`); default the body's
    /// own axes.
    pub rotation_deg: Option<V3>,
    /// The wrapping segment, counted from 0 at the origin; default the last (to the insertion).
    pub segment: Option<Spanned<usize>>,
}

/// A point on a body.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    /// Body name.
    pub body: Spanned<String>,
    /// Point (mm) in the body's own frame.
    pub point_mm: V3,
}

/// A ligament bundle.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct LigamentSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// k (N per unit strain).
    pub stiffness_n_per_strain: Spanned<f64>,
    /// Origin.
    pub origin: PointSpec,
    /// Insertion.
    pub insertion: PointSpec,
    /// Via points in path order.
    #[serde(default)]
    pub via: Vec<PointSpec>,
    /// A segment of the path wrapping over an obstacle fixed to a body.
    pub wrap: Option<WrapSpec>,
    /// Zero-load length (mm); or give `reference_strain`.
    pub zero_load_length_mm: Option<Spanned<f64>>,
    /// Strain at the assembly pose (l0 = l_assembly/(ε_R + 1)).
    pub reference_strain: Option<Spanned<f64>>,
    /// Damping (N·s/mm), default 0.5.
    pub damping_ns_per_mm: Option<Spanned<f64>>,
    /// Toe-region strain ε_L, default 0.03.
    pub toe_strain: Option<Spanned<f64>>,
}

/// A bushing.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct BushingSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// Frame 1 body.
    pub body1: Spanned<String>,
    /// Frame 2 body.
    pub body2: Spanned<String>,
    /// Common origin of both frames at assembly (mm, world).
    pub origin_mm: V3,
    /// Frame axes at assembly (deg, rotations about x, y, z of the world axes).
    pub rotation_deg: Option<V3>,
    /// Translational stiffness (N/mm) along the frame axes.
    #[serde(default)]
    pub stiffness_n_per_mm: Option<V3>,
    /// Translational damping (N·s/mm).
    #[serde(default)]
    pub damping_ns_per_mm: Option<V3>,
    /// Rotational stiffness (N·mm/deg).
    #[serde(default)]
    pub rot_stiffness_nmm_per_deg: Option<V3>,
    /// Rotational damping (N·mm·s/deg).
    #[serde(default)]
    pub rot_damping_nmms_per_deg: Option<V3>,
}

/// Friction of a contact.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct FrictionSpec {
    /// μ_s.
    #[serde(rename = "static")]
    pub mu_static: Spanned<f64>,
    /// μ_d.
    #[serde(rename = "dynamic")]
    pub mu_dynamic: Spanned<f64>,
    /// v_s (mm/s), default 1.
    pub stiction_mm_s: Option<Spanned<f64>>,
    /// v_d (mm/s), default 10.
    pub transition_mm_s: Option<Spanned<f64>>,
}

/// A contact.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// Unique name.
    pub name: Spanned<String>,
    /// `hertz` or `foundation`.
    pub law: Spanned<String>,
    /// Body whose mesh is sampled (the softer one).
    pub sampled: Spanned<String>,
    /// Body whose closed mesh is the target.
    pub target: Spanned<String>,
    /// Samples: mesh vertices (hertz) or triangles (foundation) whose normal, in the sampled
    /// body's frame at assembly, is within 60° of this direction (not for a sphere).
    pub sample_direction: Option<V3>,
    /// `geometry = "sphere"`: the sphere on the sampled body.
    pub sphere: Option<SphereSpec>,
    /// Only the part of the sampled mesh on one side of a plane (a one-piece insert whose two
    /// compartments are two contacts).
    pub sampled_side: Option<SideSpec>,
    /// Hertz: K (N/mm^e).
    pub stiffness_n_per_mm_e: Option<Spanned<f64>>,
    /// Hertz: e.
    pub exponent: Option<Spanned<f64>>,
    /// C_max (N·s/mm); per element for a foundation.
    pub max_damping_ns_per_mm: Option<Spanned<f64>>,
    /// δ_max (mm).
    pub damping_ramp_mm: Option<Spanned<f64>>,
    /// Hertz: node spacing of the sampled surface's height grid (mm), default 1.
    pub grid_mm: Option<Spanned<f64>>,
    /// Hertz: `sampled` (default: the sampled surface's interpolated depth against the target
    /// mesh) or `analytic` (the built-in implant's surfaces in closed form).
    pub geometry: Option<Spanned<String>>,
    /// Foundation on a mesh target: `smooth` (default: each element's depth the mesh's smooth
    /// signed distance) or `flat` (the distance to the faceted mesh as it is).
    pub distance: Option<Spanned<String>>,
    /// Foundation: check every rebuilt candidate list for regions of contact apart from it
    /// (exact where the flood fill alone is not; default false: see docs/model-format.md).
    pub island_guard: Option<Spanned<bool>>,
    /// Foundation: E (MPa).
    pub modulus_mpa: Option<Spanned<f64>>,
    /// Foundation: ν.
    pub poisson: Option<Spanned<f64>>,
    /// Foundation: layer thickness h (mm).
    pub layer_thickness_mm: Option<Spanned<f64>>,
    /// Friction.
    pub friction: Option<FrictionSpec>,
}

/// A sphere on a body: its centre in the body's own frame (mm) and radius (mm).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    /// Centre (mm, the body's own frame).
    pub centre_mm: V3,
    /// Radius (mm).
    pub radius_mm: Spanned<f64>,
}

/// A plane's positive side, in a body's own frame: the triangles whose centroid c has
/// (c − point)·normal > 0.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct SideSpec {
    /// A point of the plane (mm).
    pub point_mm: V3,
    /// The normal, towards the side kept.
    pub normal: V3,
}

/// `[scenario]`.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSpec {
    /// `passive_flexion` or `squat`.
    pub kind: Spanned<String>,
    /// Passive flexion: the driven revolute joint.
    pub drive_joint: Option<Spanned<String>>,
    /// Passive flexion: first reported driver angle (deg).
    pub start_deg: Option<Spanned<f64>>,
    /// Passive flexion: last reported driver angle (deg).
    pub end_deg: Option<Spanned<f64>>,
    /// Passive flexion: report step (deg).
    pub step_deg: Option<Spanned<f64>>,
    /// Squat: the controller (and its muscles) that holds the hip to its setpoint.
    pub controller: Option<Spanned<String>>,
    /// Squat: the ankle (a point_on_line joint: its origin is the ankle's centre).
    pub ankle_joint: Option<Spanned<String>>,
    /// Squat: end time (s).
    pub end_s: Option<Spanned<f64>>,
    /// Squat: the knee flexion (Grood–Suntay) at which it stops (deg), default 90.
    pub stop_flexion_deg: Option<Spanned<f64>>,
    /// Squat: the rows' interval (ms), default 5.
    pub record_every_ms: Option<Spanned<f64>>,
    /// Squat: the body weight that forces are given in multiples of (kg).
    pub body_weight_kg: Option<Spanned<f64>>,
    /// Squat: the centres of the spheres inscribing the medial and lateral condyles (mm, the
    /// femoral frame): the transepicondylar axis of Fig. 42, and the points whose
    /// anteroposterior positions are measured.
    pub condyle_centres_mm: Option<[V3; 2]>,
    /// Squat: the tibial tray's anterior edge along the tibial frame's x (mm): the origin of
    /// the condyles' anteroposterior positions (negative: posterior of it).
    pub tray_anterior_mm: Option<Spanned<f64>>,
}
