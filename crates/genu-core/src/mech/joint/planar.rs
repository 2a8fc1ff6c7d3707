//! Planar joint: the child's point stays in a plane fixed in the parent and the child rotates
//! only about the plane's normal (3 equations),
//!
//! ```text
//!     g[0]    = n · (x_c − x_p)            n: the plane's normal, fixed in the parent
//!     g[1..3] = n · b_k                    b₁, b₂ ⟂ n at assembly, fixed in the child
//! ```
//!
//! For example a tibia held in the sagittal plane (a drawer test).

use super::{add_offset_rows, add_perpendicular_rows, Constraint};
use crate::force::{Attachment, EvalContext};
use crate::math::Vec3;
use nalgebra::DMatrix;

/// Planar joint: in-plane translation and rotation about the normal (3 equations).
#[derive(Debug, Clone)]
pub struct Planar {
    /// Name.
    pub name: String,
    /// A point of the plane, on the parent.
    pub on_parent: Attachment,
    /// The point kept in the plane, on the child.
    pub on_child: Attachment,
    /// The plane's normal in the parent (unit, body axes).
    pub normal_parent: Vec3,
    /// Two unit vectors ⟂ the normal in the child (body axes).
    pub perp_child: [Vec3; 2],
}

impl Constraint for Planar {
    fn name(&self) -> &str {
        &self.name
    }
    fn count(&self) -> usize {
        3
    }
    fn eval(&self, ctx: &EvalContext, g: &mut [f64], jac: &mut DMatrix<f64>, row: usize) {
        let (p, c) = (self.on_parent.body, self.on_child.body);
        let n = ctx.states[p].world_from_body.r * self.normal_parent;
        add_offset_rows(ctx, &self.on_parent, &self.on_child, &[n], g, jac, row);
        let b = self
            .perp_child
            .map(|bk| ctx.states[c].world_from_body.r * bk);
        add_perpendicular_rows(
            ctx.bodies[p].dof,
            ctx.bodies[c].dof,
            &n,
            &b,
            &mut g[1..],
            jac,
            row + 1,
        );
    }
}
