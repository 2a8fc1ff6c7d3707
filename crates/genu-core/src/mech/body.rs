//! Rigid bodies, poses and body states.

use crate::math::{exp_so3, Mat3, Vec3};

/// A body's index in its system's bodies, and in every per-body vector of a run (states,
/// poses): typed, so that a body is never taken for another count or offset. Any slice or
/// vector is indexed by it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct BodyId(pub usize);

impl<T> std::ops::Index<BodyId> for [T] {
    type Output = T;
    #[inline]
    fn index(&self, id: BodyId) -> &T {
        &self[id.0]
    }
}

impl<T> std::ops::IndexMut<BodyId> for [T] {
    #[inline]
    fn index_mut(&mut self, id: BodyId) -> &mut T {
        &mut self[id.0]
    }
}

impl<T> std::ops::Index<BodyId> for Vec<T> {
    type Output = T;
    #[inline]
    fn index(&self, id: BodyId) -> &T {
        &self[id.0]
    }
}

impl<T> std::ops::IndexMut<BodyId> for Vec<T> {
    #[inline]
    fn index_mut(&mut self, id: BodyId) -> &mut T {
        &mut self[id.0]
    }
}

/// Pose of a body: rotation `r` (world from body axes) and position `p` of its centre of
/// mass (m). A point with body-frame coordinates `y` (relative to the centre of mass) is at
/// `r * y + p`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// World-from-body rotation.
    pub r: Mat3,
    /// Centre of mass in the world (m).
    pub p: Vec3,
}

impl Pose {
    /// The identity pose.
    pub fn identity() -> Pose {
        Pose {
            r: Mat3::identity(),
            p: Vec3::zeros(),
        }
    }
    /// World coordinates of a body point (COM-relative body coordinates).
    #[inline]
    pub fn apply(&self, y: &Vec3) -> Vec3 {
        self.r * y + self.p
    }
    /// Body coordinates (COM-relative) of a world point.
    #[inline]
    pub fn inverse_apply(&self, x: &Vec3) -> Vec3 {
        self.r.transpose() * (x - self.p)
    }
    /// This pose moved by the increment `(δp, δθ)` (world axes).
    pub fn moved(&self, dp: &Vec3, dtheta: &Vec3) -> Pose {
        Pose {
            r: exp_so3(dtheta) * self.r,
            p: self.p + dp,
        }
    }
    /// Composition `self ∘ other` (other expressed in self's frame).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            r: self.r * other.r,
            p: self.apply(&other.p),
        }
    }
    /// Inverse pose.
    pub fn inverse(&self) -> Pose {
        let rt = self.r.transpose();
        Pose {
            r: rt,
            p: -(rt * self.p),
        }
    }
}

/// Position and velocity of one body.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// The body's pose in the world (its centre-of-mass frame).
    pub world_from_body: Pose,
    /// Centre-of-mass velocity (m/s, world).
    pub v: Vec3,
    /// Angular velocity (rad/s, world).
    pub w: Vec3,
}

impl BodyState {
    /// At rest at `pose`.
    pub fn at_rest(pose: Pose) -> BodyState {
        BodyState {
            world_from_body: pose,
            v: Vec3::zeros(),
            w: Vec3::zeros(),
        }
    }
    /// Velocity of the point at world lever `r` from the centre of mass.
    #[inline]
    pub fn point_velocity(&self, r: &Vec3) -> Vec3 {
        self.v + self.w.cross(r)
    }
}

/// A prescribed motion: pose, velocity and angular velocity as functions of time.
pub type PrescribedFn = std::sync::Arc<dyn Fn(f64) -> BodyState + Send + Sync>;

/// How a body moves.
#[derive(Clone)]
pub enum Motion {
    /// Fixed in space (the ground, or a body welded to it).
    Fixed,
    /// Free, 6 degrees of freedom, subject to forces and constraints.
    Free,
    /// Moves as a given function of time (e.g. a driven revolute joint to the ground).
    Prescribed(PrescribedFn),
}

impl std::fmt::Debug for Motion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Motion::Fixed => write!(f, "Fixed"),
            Motion::Free => write!(f, "Free"),
            Motion::Prescribed(_) => write!(f, "Prescribed"),
        }
    }
}

/// A rigid body of the system.
#[derive(Debug, Clone)]
pub struct Body {
    /// Unique name.
    pub name: String,
    /// Mass (kg).
    pub mass_kg: f64,
    /// Inertia about the centre of mass in body axes (kg·m²).
    pub inertia_kg_m2: Mat3,
    /// How it moves.
    pub motion: Motion,
    /// Offset of its first degree of freedom in the system's vectors (free bodies only).
    pub dof: Option<usize>,
}
