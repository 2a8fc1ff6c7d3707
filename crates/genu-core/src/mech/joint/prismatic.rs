//! Prismatic joint (slider): the child keeps the parent's orientation and slides along an
//! axis fixed in the parent (5 equations),
//!
//! ```text
//!     g[0..3] = u_i · w_{i+1 mod 3}        u: a triad fixed in the parent, w: the same triad
//!                                          at assembly, fixed in the child (orientation lock;
//!                                          u_i × w_{i+1} = u_{i+2} there, so the rows span
//!                                          every rotation)
//!     g[3..5] = u_k · (x_c − x_p), k = 1, 2   u₀ is the axis, so u₁, u₂ ⟂ it
//! ```
//!
//! with x_p, x_c the joint origin on each body (coincident at assembly).

use super::{add_offset_rows, add_perpendicular_rows, Constraint};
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
    /// An orthonormal triad in the parent (body axes), the sliding axis first.
    pub triad_parent: [Vec3; 3],
    /// The same world triad at assembly, in the child (body axes).
    pub triad_child: [Vec3; 3],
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
        let (rp, rc) = (
            ctx.states[p].world_from_body.r,
            ctx.states[c].world_from_body.r,
        );
        let u = self.triad_parent.map(|uk| rp * uk);
        let w = self.triad_child.map(|wk| rc * wk);
        for i in 0..3 {
            add_perpendicular_rows(
                ctx.bodies[p].dof,
                ctx.bodies[c].dof,
                &u[i],
                &[w[(i + 1) % 3]],
                &mut g[i..],
                jac,
                row + i,
            );
        }
        add_offset_rows(
            ctx,
            &self.on_parent,
            &self.on_child,
            &u[1..],
            &mut g[3..],
            jac,
            row + 3,
        );
    }
}
