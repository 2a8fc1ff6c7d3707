//! Prismatic joint (slider): the child keeps the parent's orientation and slides along an
//! axis fixed in the parent (5 equations),
//!
//! ```text
//!     g[0..3] = u_i · w_{i+1 mod 3}        u: a triad fixed in the parent, w: the same triad
//!                                          at assembly, fixed in the child (orientation lock;
//!                                          u_i × w_{i+1} = u_{i+2} there, so the rows span
//!                                          every rotation)
//!     g[3..5] = n_k · (x_c − x_p)          n₁, n₂ ⟂ the axis, fixed in the parent
//! ```
//!
//! with x_p, x_c the joint origin on each body (coincident at assembly).

use super::{add_offset_row, add_perpendicular_row, Constraint};
use crate::force::{Attachment, EvalContext};
use crate::math::Vec3;
use nalgebra::DMatrix;

/// Prismatic joint: orientation locked, translation only along the axis (5 equations).
#[derive(Debug, Clone)]
pub struct Prismatic {
    /// Name.
    pub name: String,
    /// Joint origin on the parent.
    pub on_parent: Attachment,
    /// Joint origin on the child.
    pub on_child: Attachment,
    /// An orthonormal triad in the parent (body axes).
    pub triad_parent: [Vec3; 3],
    /// The same world triad at assembly, in the child (body axes).
    pub triad_child: [Vec3; 3],
    /// Two unit vectors ⟂ the sliding axis in the parent (body axes).
    pub perp_parent: [Vec3; 2],
}

impl Constraint for Prismatic {
    fn name(&self) -> &str {
        &self.name
    }
    fn count(&self) -> usize {
        5
    }
    fn eval(&self, ctx: &EvalContext, g: &mut [f64], jac: &mut DMatrix<f64>, row: usize) {
        let (p, c) = (self.on_parent.body, self.on_child.body);
        let (rp, rc) = (ctx.states[p].pose.r, ctx.states[c].pose.r);
        for i in 0..3 {
            let u = rp * self.triad_parent[i];
            let w = rc * self.triad_child[(i + 1) % 3];
            g[i] = add_perpendicular_row(ctx.bodies[p].dof, ctx.bodies[c].dof, &u, &w, jac, row + i);
        }
        for (k, nk) in self.perp_parent.iter().enumerate() {
            g[3 + k] = add_offset_row(ctx, &self.on_parent, &self.on_child, &(rp * nk), jac, row + 3 + k);
        }
    }
}
