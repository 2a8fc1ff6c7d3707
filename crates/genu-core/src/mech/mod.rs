//! Rigid-body mechanics: bodies and their state, the load accumulator every force element
//! writes into, joints/constraints, the [`system::System`] that evaluates them all, and the
//! [`workspace::Workspace`] a run keeps its per-element state in.
//!
//! Coordinates: each free body has 6 degrees of freedom `Δ = (δp, δθ)` — a translation of its
//! centre of mass and a rotation vector, both in world axes, applied as
//! `p ← p + δp`, `R ← exp(δθ) R`. Velocities are `(v, ω)`: centre-of-mass velocity and world
//! angular velocity. Generalised forces are `(f, τ)`: net force and torque about the centre
//! of mass. Every Jacobian is with respect to these increments (the "left-trivialised"
//! derivative), which is what Newton and the implicit integrator need.

pub mod body;
pub mod joint;
pub mod loads;
pub mod split;
pub mod system;
pub mod workspace;

pub use body::{Body, BodyId, BodyState, Motion, Pose};
pub use loads::Loads;
pub use system::{EvalOptions, System};
pub use workspace::{Scratch, Workspace};
