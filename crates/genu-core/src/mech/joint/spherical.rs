//! Spherical joint (ball and socket): a point shared by two bodies (3 equations),
//!
//! ```text
//!     g = x_c − x_p
//! ```
//!
//! The child may rotate in every way about the centre.

use super::{add_point_rows, Constraint};
use crate::force::{Attachment, EvalContext};
use nalgebra::DMatrix;

/// Spherical joint: a point shared by two bodies (3 equations).
#[derive(Debug, Clone)]
pub struct Spherical {
    /// Name.
    pub name: String,
    /// Joint centre on the parent.
    pub on_parent: Attachment,
    /// Joint centre on the child.
    pub on_child: Attachment,
}

impl Constraint for Spherical {
    fn name(&self) -> &str {
        &self.name
    }
    fn count(&self) -> usize {
        3
    }
    fn eval(&self, ctx: &EvalContext, g: &mut [f64], jac: &mut DMatrix<f64>, row: usize) {
        add_point_rows(ctx, &self.on_parent, &self.on_child, g, jac, row);
    }
}
