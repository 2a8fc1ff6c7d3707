//! Joints. Fixed joints are welded at build time (one rigid body); a revolute joint driven to
//! the ground makes its child a prescribed body; every other joint is a holonomic constraint
//! ([`Constraint`]) solved with Lagrange multipliers by both solvers. One file per
//! primitive, each with its equations in its doc comment:
//!
//! | joint | equations | the child may |
//! |---|---|---|
//! | [`Spherical`] | 3 | rotate about the centre |
//! | [`Revolute`] | 5 | rotate about the axis |
//! | [`Prismatic`] | 5 | slide along the axis |
//! | [`Planar`] | 3 | move in the plane and rotate about its normal |
//! | [`PointOnLine`] | 2 | move its point along the line and rotate freely |
//!
//! The equations are built from three kinds of row, shared here: a point of the child on a
//! point of the parent ([`add_point_rows`]), child-fixed directions perpendicular to a
//! parent-fixed one ([`add_perpendicular_rows`]), and the offset between the two points along
//! parent-fixed directions ([`add_offset_rows`]).
//!
//! Jacobians are with respect to each body's increments `(δp, δθ)` (world axes, rotation
//! applied on the left: see [`crate::mech`]).

mod planar;
mod point_on_line;
mod prismatic;
mod revolute;
mod spherical;

pub use planar::Planar;
pub use point_on_line::PointOnLine;
pub use prismatic::Prismatic;
pub use revolute::Revolute;
pub use spherical::Spherical;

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

/// Adds the 3×3 block `m` into `jac` at row `r`, column `c`.
fn add_block(jac: &mut DMatrix<f64>, r: usize, c: usize, m: &Mat3) {
    for i in 0..3 {
        for j in 0..3 {
            jac[(r + i, c + j)] += m[(i, j)];
        }
    }
}

/// Adds the 1×3 row `v` into `jac` at row `r`, columns `c..c + 3`.
fn add_row(jac: &mut DMatrix<f64>, r: usize, c: usize, v: &Vec3) {
    for j in 0..3 {
        jac[(r, c + j)] += v[j];
    }
}

/// `g[0..3] = x_c − x_p`: the child's point on the parent's (3 rows from `row`).
/// `δ(x_c − x_p) = δp_c − [r_c]× δθ_c − δp_p + [r_p]× δθ_p`, with `r` the world lever of
/// each point from its body's centre of mass.
fn add_point_rows(
    ctx: &EvalContext,
    on_parent: &Attachment,
    on_child: &Attachment,
    g: &mut [f64],
    jac: &mut DMatrix<f64>,
    row: usize,
) {
    let (xp, rp, dp, _) = ctx.point(on_parent);
    let (xc, rc, dc, _) = ctx.point(on_child);
    let d = xc - xp;
    g[0] = d.x;
    g[1] = d.y;
    g[2] = d.z;
    if let Some(o) = dc {
        add_block(jac, row, o, &Mat3::identity());
        add_block(jac, row, o + 3, &(-skew(&rc)));
    }
    if let Some(o) = dp {
        add_block(jac, row, o, &(-Mat3::identity()));
        add_block(jac, row, o + 3, &skew(&rp));
    }
}

/// `g[k] = a · b_k` for `a` fixed in the parent and each `b_k` fixed in the child (world
/// vectors given; one row each from `row`): zero keeps them perpendicular.
/// `δ(a·b) = (δθ_p × a)·b + a·(δθ_c × b) = δθ_p·(a × b) − δθ_c·(a × b)`.
fn add_perpendicular_rows(
    parent: Option<usize>,
    child: Option<usize>,
    a: &Vec3,
    b: &[Vec3],
    g: &mut [f64],
    jac: &mut DMatrix<f64>,
    row: usize,
) {
    for (k, bk) in b.iter().enumerate() {
        let axb = a.cross(bk);
        if let Some(o) = parent {
            add_row(jac, row + k, o + 3, &axb);
        }
        if let Some(o) = child {
            add_row(jac, row + k, o + 3, &(-axb));
        }
        g[k] = a.dot(bk);
    }
}

/// `g[k] = n_k · (x_c − x_p)` for each `n_k` fixed in the parent (world vectors given; one row
/// each from `row`): the offset of the child's point from the parent's along `n_k`. With
/// `d = x_c − x_p`:
/// `δg = n·δd + (δθ_p × n)·d = n·δp_c + (r_c × n)·δθ_c − n·δp_p + (n × d − r_p × n)·δθ_p`.
fn add_offset_rows(
    ctx: &EvalContext,
    on_parent: &Attachment,
    on_child: &Attachment,
    n: &[Vec3],
    g: &mut [f64],
    jac: &mut DMatrix<f64>,
    row: usize,
) {
    let (xp, rp, dp, _) = ctx.point(on_parent);
    let (xc, rc, dc, _) = ctx.point(on_child);
    let d = xc - xp;
    for (k, nk) in n.iter().enumerate() {
        if let Some(o) = dc {
            add_row(jac, row + k, o, nk);
            add_row(jac, row + k, o + 3, &rc.cross(nk));
        }
        if let Some(o) = dp {
            add_row(jac, row + k, o, &(-nk));
            add_row(jac, row + k, o + 3, &(nk.cross(&d) - rp.cross(nk)));
        }
        g[k] = nk.dot(&d);
    }
}

/// Two unit vectors perpendicular to the unit vector `a` and to each other (`a × p1 = p2`).
pub fn perpendiculars(a: &Vec3) -> [Vec3; 2] {
    let p1 = if a.x.abs() < 0.9 {
        a.cross(&Vec3::x()).normalize()
    } else {
        a.cross(&Vec3::y()).normalize()
    };
    [p1, a.cross(&p1)]
}
