//! Point-on-line joint: a point of the child stays on a line fixed in the parent, and the child
//! may rotate freely about it (2 equations),
//!
//! ```text
//!     g[k] = n_k · (x_c − x_p),   k = 1, 2      n₁, n₂ ⟂ the line, fixed in the parent
//! ```
//!
//! with x_p a point of the line. For example an ankle that can neither rise nor move
//! anteroposteriorly, only slide mediolaterally and turn (the squat's foot on the ground).

use super::{add_offset_rows, Constraint};
use crate::force::{Attachment, EvalContext};
use crate::math::Vec3;
use nalgebra::DMatrix;

/// Point-on-line joint: the child's point on a parent line, rotations free (2 equations).
#[derive(Debug, Clone)]
pub struct PointOnLine {
    /// Name.
    pub name: String,
    /// A point of the line, on the parent.
    pub on_parent: Attachment,
    /// The point kept on the line, on the child.
    pub on_child: Attachment,
    /// Two unit vectors ⟂ the line and to each other, in the parent (body axes).
    pub perp_parent: [Vec3; 2],
}

impl Constraint for PointOnLine {
    fn name(&self) -> &str {
        &self.name
    }
    fn count(&self) -> usize {
        2
    }
    fn eval(&self, ctx: &EvalContext, g: &mut [f64], jac: &mut DMatrix<f64>, row: usize) {
        let r = ctx.states[self.on_parent.body].world_from_body.r;
        let n = self.perp_parent.map(|nk| r * nk);
        add_offset_rows(ctx, &self.on_parent, &self.on_child, &n, g, jac, row);
    }
}
