//! Joints. Fixed joints are welded at build time (one rigid body); a revolute joint driven to
//! the ground makes its child a prescribed body; an undriven revolute is a constraint
//! (`Constraint`) solved with Lagrange multipliers. Further primitives (prismatic, spherical,
//! planar, in-plane, in-line) implement [`Constraint`] the same way, one file each.

use crate::force::{Attachment, EvalContext};
use crate::math::{skew, Mat3, Vec3};
use nalgebra::DMatrix;

/// A holonomic constraint g(q) = 0 between bodies.
pub trait Constraint: Send + Sync {
    /// Name.
    fn name(&self) -> &str;
    /// Number of scalar equations.
    fn count(&self) -> usize;
    /// Residuals into `g` and their Jacobian rows (w.r.t. the system dofs) into `rows`
    /// starting at row `row`.
    fn eval(&self, ctx: &EvalContext, g: &mut [f64], jac: &mut DMatrix<f64>, row: usize);
}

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
        let (xp, rp, dp, _) = ctx.point(&self.on_parent);
        let (xc, rc, dc, _) = ctx.point(&self.on_child);
        let d = xc - xp;
        g[0] = d.x;
        g[1] = d.y;
        g[2] = d.z;
        let a = ctx.states[self.on_parent.body].pose.r * self.axis_parent;
        let b = self.perp_child.map(|p| ctx.states[self.on_child.body].pose.r * p);
        g[3] = a.dot(&b[0]);
        g[4] = a.dot(&b[1]);
        let put = |jac: &mut DMatrix<f64>, r: usize, c: usize, m: &Mat3| {
            for i in 0..3 {
                for j in 0..3 {
                    jac[(r + i, c + j)] += m[(i, j)];
                }
            }
        };
        if let Some(o) = dc {
            put(jac, row, o, &Mat3::identity());
            put(jac, row, o + 3, &(-skew(&rc)));
        }
        if let Some(o) = dp {
            put(jac, row, o, &(-Mat3::identity()));
            put(jac, row, o + 3, &skew(&rp));
        }
        // δ(a·b) = (δθ_p × a)·b + a·(δθ_c × b) = δθ_p·(a × b) − δθ_c·(a × b)
        for (k, bk) in b.iter().enumerate() {
            let axb = a.cross(bk);
            for j in 0..3 {
                if let Some(o) = dp {
                    jac[(row + 3 + k, o + 3 + j)] += axb[j];
                }
                if let Some(o) = dc {
                    jac[(row + 3 + k, o + 3 + j)] -= axb[j];
                }
            }
        }
    }
}
