//! Revolute joint: a point and an axis shared by two bodies (5 equations),
//!
//! ```text
//!     g[0..3] = x_c − x_p                  the joint centre, on each body
//!     g[3]    = a · b₁,   g[4] = a · b₂    a: the axis, fixed in the parent;
//!                                          b₁, b₂ ⟂ the axis at assembly, fixed in the child
//! ```

use super::{add_perpendicular_rows, add_point_rows, Constraint};
use crate::force::{Attachment, EvalContext};
use crate::math::Vec3;
use nalgebra::DMatrix;

/// Revolute joint: a point and an axis shared by two bodies (5 equations).
#[derive(Debug, Clone)]
pub struct Revolute {
    /// Name.
    pub name: String,
    /// Joint centre on the parent.
    pub on_parent: Attachment,
    /// Joint centre on the child.
    pub on_child: Attachment,
    /// Axis in the parent (unit, body axes).
    pub axis_parent: Vec3,
    /// Two unit vectors ⟂ the axis in the child (body axes).
    pub perp_child: [Vec3; 2],
}

impl Constraint for Revolute {
    fn name(&self) -> &str {
        &self.name
    }
    fn count(&self) -> usize {
        5
    }
    fn eval(&self, ctx: &EvalContext, g: &mut [f64], jac: &mut DMatrix<f64>, row: usize) {
        add_point_rows(ctx, &self.on_parent, &self.on_child, g, jac, row);
        let (p, c) = (self.on_parent.body, self.on_child.body);
        let a = ctx.states[p].world_from_body.r * self.axis_parent;
        let b = self
            .perp_child
            .map(|bk| ctx.states[c].world_from_body.r * bk);
        add_perpendicular_rows(
            ctx.bodies[p].dof,
            ctx.bodies[c].dof,
            &a,
            &b,
            &mut g[3..],
            jac,
            row + 3,
        );
    }
}
