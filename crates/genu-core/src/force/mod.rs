//! Force elements, one per file, each with its law in its doc comment. Every element adds its
//! generalised forces, their Jacobians and (where it has one) its potential energy to a
//! [`Loads`], and writes its reportable outputs (forces, strains, contact points) to a slice
//! named by [`ForceElement::outputs`].
//!
//! Jacobians: position derivatives are exact for all conservative parts, and friction's
//! dependence on the normal force is included. For the velocity-dependent parts (damping,
//! friction) the velocity Jacobian is exact; the rest of their position Jacobian (the change
//! of lever arms, normals and weights with position) is neglected — it vanishes at rest, where
//! the tests of `K` work.

pub mod body_force;
pub mod bushing;
pub mod contact_analytic;
pub mod contact_ef;
pub mod contact_hertz;
pub mod contact_sphere;
mod contact_terms;
pub mod friction;
pub mod gravity;
pub mod ligament;
pub mod muscle;
pub mod path;

use crate::math::Vec3;
use crate::mech::{Body, BodyId, BodyState, EvalOptions, Loads, Scratch};

/// A point fixed in a body: body index and COM-relative body coordinates (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attachment {
    /// Body index in the system.
    pub body: BodyId,
    /// Position relative to the body's centre of mass, body axes (m).
    pub local: Vec3,
}

/// A contact's name and its two bodies: A, carrying the sampled surface (the softer part, an
/// insert), and B, the target.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ContactPair {
    /// Name (e.g. `medial`).
    pub name: String,
    /// Body index of A.
    pub body_a: BodyId,
    /// Body index of B.
    pub body_b: BodyId,
}

/// What an element sees: the bodies and their current states.
pub struct EvalContext<'a> {
    /// Bodies (mass, motion, dof offsets).
    pub bodies: &'a [Body],
    /// Their states.
    pub states: &'a [BodyState],
    /// Whether viscous damping (ligament, contact, bushing) acts. The quasi-static solver
    /// turns it off: it vanishes in the quasi-static limit. Friction always acts.
    pub damping: bool,
    /// Whether friction has its stiction peak (μ_s); off, μ rises to μ_d and stays there.
    pub stiction: bool,
    /// The time of the state (s; see [`EvalOptions::t`]).
    pub t: f64,
    /// Whether controllers take their ideal limit ([`EvalOptions::ideal_control`]).
    pub ideal_control: bool,
    /// The evaluated element's auxiliary ODE states ([`ForceElement::aux_count`]; empty for
    /// an element without, or where the caller integrates none: read them as their initial
    /// values then).
    pub aux: &'a [f64],
    /// The index of the element's first auxiliary state among the system's (its rows and
    /// columns in the [`Loads`]' auxiliary blocks).
    pub aux_base: usize,
}

impl<'a> EvalContext<'a> {
    /// The context of `states` of `bodies` with the dynamic effects `options` switches.
    pub fn new(bodies: &'a [Body], states: &'a [BodyState], options: EvalOptions) -> Self {
        EvalContext {
            bodies,
            states,
            damping: options.damping,
            stiction: options.stiction,
            t: options.t,
            ideal_control: options.ideal_control,
            aux: &[],
            aux_base: 0,
        }
    }

    /// World position, world lever from the COM, dof offset and velocity of an attachment.
    #[inline]
    pub fn point(&self, a: &Attachment) -> (Vec3, Vec3, Option<usize>, Vec3) {
        let s = &self.states[a.body];
        let r = s.world_from_body.r * a.local;
        (
            s.world_from_body.p + r,
            r,
            self.bodies[a.body].dof,
            s.point_velocity(&r),
        )
    }

    /// Pose of body `a`'s COM frame in body `b`'s COM frame (`b`-from-`a`).
    #[inline]
    pub fn b_from_a(&self, b: BodyId, a: BodyId) -> crate::mech::Pose {
        self.states[b]
            .world_from_body
            .inverse()
            .compose(&self.states[a].world_from_body)
    }
}

/// Category of a force element (separate buffers in the record).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    /// Ligament bundles.
    Ligament,
    /// Contacts.
    Contact,
    /// Bushings and springs.
    Bushing,
    /// Gravity.
    Gravity,
    /// Muscles.
    Muscle,
    /// External loads a scenario applies (a stress test's moment).
    External,
}

/// Whether `body` is fixed or prescribed (has no dofs): a mesh contact against such a target
/// (a knee's compartments in a flexion) is [`ForceElement::detached`].
pub(crate) fn without_dofs(bodies: &[Body], body: BodyId) -> bool {
    bodies.get(body.0).is_some_and(|b| b.dof.is_none())
}

/// A force element.
pub trait ForceElement: Send + Sync {
    /// Unique name.
    fn name(&self) -> &str;
    /// Category.
    fn category(&self) -> Category;
    /// Names of the outputs, with units (e.g. `force_N`).
    fn outputs(&self) -> Vec<&'static str>;
    /// The outputs' names as the system numbers and labels them: [`ForceElement::outputs`],
    /// unless the element's names depend on its configuration (a muscle group's per-muscle
    /// forces), which override this instead.
    fn output_names(&self) -> Vec<String> {
        self.outputs().into_iter().map(str::to_string).collect()
    }
    /// `(states, scratch) => (loads += this element's Q, K, D, U; out = its outputs;
    /// scratch = its warm start for the next call)`. The loads and outputs are a function of
    /// the states alone; `scratch` (this element's part of the run's
    /// [`crate::mech::Workspace`]) only makes finding them cheaper.
    fn eval(&self, ctx: &EvalContext, scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]);
    /// For contacts: the smallest signed distance (m) between the sampled surface and the
    /// target at these states (negative when penetrating) if it is below `below` (m), else
    /// some value ≥ `below` (the caller wants the least over several contacts: a contact
    /// farther than one already measured need not be measured exactly; `f64::INFINITY` asks
    /// for the exact value); `None` for other elements.
    /// `scratch` as for [`ForceElement::eval`].
    fn clearance(&self, _ctx: &EvalContext, _scratch: &mut Scratch, _below: f64) -> Option<f64> {
        None
    }
    /// For ligaments: the zero-load length (m).
    fn zero_load_length(&self) -> Option<f64> {
        None
    }
    /// For ligaments: sets the zero-load length (m); ignored by other elements.
    fn set_zero_load_length(&mut self, _l0: f64) {}
    /// For ligaments: the bundle itself, for what varies its parameters (the Monte Carlo's
    /// samples: stiffness, attachments); `None` for other elements.
    fn as_ligament_mut(&mut self) -> Option<&mut ligament::Ligament> {
        None
    }
    /// For contacts: the body carrying the sampled surface (whose COM frame the contact point
    /// outputs use).
    fn sampled_body(&self) -> Option<BodyId> {
        None
    }
    /// For ligaments: the path's points, origin to insertion (for display).
    fn path(&self) -> &[Attachment] {
        &[]
    }
    /// What makes this element's law invalid at a state, from its outputs there (an elastic
    /// foundation's element through its layer): a sentence to report, or `None`.
    fn limit_violation(&self, _out: &[f64]) -> Option<String> {
        None
    }
    /// For a contact of discrete elements (an elastic foundation): each element's centre
    /// (COM-relative coordinates of [`ForceElement::sampled_body`], m) and pressure (Pa: its
    /// normal force, damping included, over its area; 0 where it does not touch) at `ctx`'s
    /// state — its pressure map.
    fn pressure_map(&self, _ctx: &EvalContext) -> Option<Vec<(Vec3, f64)>> {
        None
    }
    /// How many auxiliary ODE states the element carries (a controller's integral): states
    /// z with rates ż = r(q, v, z, t) that the dynamic integrator solves with the mechanics.
    /// Its [`ForceElement::eval`] then writes r into the loads' `aux_rate` and, with the
    /// Jacobian, ∂Q/∂z, ∂r/∂Δ, ∂r/∂(v, ω) and ∂r/∂z into their auxiliary blocks, at its rows
    /// `ctx.aux_base ..` (when the loads have them: [`Loads::with_aux`]).
    fn aux_count(&self) -> usize {
        0
    }
    /// Whether the element is evaluated into loads of its own and added to the system's in
    /// its turn ([`crate::mech::split`]), given the system's bodies (their dofs numbered): an
    /// element that costs much of an evaluation, which a run's helper thread can then evaluate
    /// beside the others. Such an element writes no auxiliary blocks. The mesh contacts are
    /// detached against a fixed or prescribed target (a knee's compartments in a flexion).
    /// Between two free bodies (the squat's contacts) they stay attached: detached, an
    /// element's terms are summed apart before they join the system's, which rounds them
    /// differently, and the dynamic squat's error-controlled steps carry rounding-level
    /// differences to ≈ 0.3 % of its values (docs/validation.md).
    fn detached(&self, _bodies: &[crate::mech::Body]) -> bool {
        false
    }
    /// The auxiliary states' values at the start of a run.
    fn aux_initial(&self) -> Vec<f64> {
        vec![0.0; self.aux_count()]
    }
    /// The integrator's absolute error tolerance for the auxiliary states, per step (their
    /// unit).
    fn aux_atol(&self) -> f64 {
        1.0
    }
}
