//! A sphere on body A against a target surface on body B (the patellar dome on the femoral
//! component's trochlea, thesis §3.3.2, Table 9), under the IMPACT law (thesis eq. 5):
//!
//! ```text
//!     δ = r − sd_B(c),   n = ∇sd_B(c),
//!     F = max(0, K δ^e + STEP(δ, 0, 0, δ_max, C_max) δ̇),   δ̇ = −n·(v_A(c) − v_B(c))
//! ```
//!
//! c the sphere's centre, sd_B the target's signed distance (outside positive; a closed form
//! or a mesh, [`Target`]): exact for a sphere against any surface — the point of B nearest the
//! centre is the deepest point, and the force acts along the line through the centre, so it is
//! applied there (F n on A, −F n on B). Jacobian, u = c relative to B:
//!
//! ```text
//!     ∂f/∂u = −(K e δ^(e−1) + S' δ̇) n nᵀ + F H,   ∂f/∂v = −S n nᵀ      (H = ∇²sd_B(c))
//! ```
//!
//! (S the damping's STEP, S' its slope; the rate's own dependence on n's turning is left
//! out, as in the other contacts). Friction acts at the contact point, midway between the
//! sphere's surface and B's along n, against the slip there (a rolling sphere's surface moves
//! unlike its centre), with the foundation element's terms ([`PointElement`]); its Jacobian
//! takes that point as a material point of both bodies.

use super::contact_terms::PointElement;
use super::friction::Friction;
use super::{Category, EvalContext, ForceElement};
use crate::geometry::target::Target;
use crate::math::{step, Vec3};
use crate::mech::{BodyId, Loads, Scratch};

/// Output columns of a sphere contact.
pub const SPHERE_OUTPUTS: [&str; 5] = [
    "force_N",
    "depth_mm",
    "point_x_mm",
    "point_y_mm",
    "point_z_mm",
];

/// A sphere against a target (see the module doc).
#[derive(Debug, Clone)]
pub struct SphereContact {
    /// Name.
    pub name: String,
    /// The body carrying the sphere (A).
    pub body_a: BodyId,
    /// The sphere's centre, COM-relative coordinates of A (m).
    pub centre: Vec3,
    /// Radius (m).
    pub radius: f64,
    /// The target's body (B).
    pub body_b: BodyId,
    /// The target, in B's COM frame.
    pub target: Target,
    /// Stiffness K (N/m^e).
    pub k: f64,
    /// Exponent e.
    pub e: f64,
    /// Maximum damping C_max (N·s/m).
    pub c_max: f64,
    /// Damping ramp δ_max (m).
    pub d_max: f64,
    /// Friction, if any.
    pub friction: Option<Friction>,
}

impl ForceElement for SphereContact {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::Contact
    }
    fn outputs(&self) -> Vec<&'static str> {
        SPHERE_OUTPUTS.to_vec()
    }
    fn eval(&self, ctx: &EvalContext, _: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        out.fill(0.0);
        let (sa, sb) = (&ctx.states[self.body_a], &ctx.states[self.body_b]);
        let ra = sa.world_from_body.r * self.centre;
        let x = sa.world_from_body.p + ra;
        let u = sb.world_from_body.inverse_apply(&x);
        let Some(q) = self.target.query(&u, self.radius, None, false) else {
            return;
        };
        let depth = self.radius - q.sd;
        if depth <= 0.0 {
            return;
        }
        let rot = sb.world_from_body.r;
        let (n, h) = (rot * q.normal, rot * q.hessian * rot.transpose());
        let rb = x - sb.world_from_body.p;
        let vrel = sa.point_velocity(&ra) - sb.point_velocity(&rb);
        let rate = -n.dot(&vrel);
        let (c, dc) = if ctx.damping {
            step(depth, 0.0, 0.0, self.d_max, self.c_max)
        } else {
            (0.0, 0.0)
        };
        let elastic = self.k * depth.powf(self.e);
        let fmag = elastic + c * rate;
        loads.energy += self.k * depth.powf(self.e + 1.0) / (self.e + 1.0);
        if fmag <= 0.0 {
            return;
        }
        let slope = self.k * self.e * depth.powf(self.e - 1.0) + dc * rate;
        let friction = self.friction.map(|f| match ctx.stiction {
            true => f,
            false => f.without_stiction(),
        });
        let (da, db) = (ctx.bodies[self.body_a].dof, ctx.bodies[self.body_b].dof);
        let normal = PointElement {
            n,
            h,
            grad: n,
            ra,
            rb,
            vrel,
            kel: slope,
            c,
            fmag,
        };
        normal.add_normal(loads, da, db);
        let point = x - (self.radius - 0.5 * depth) * n;
        if let Some(fr) = &friction {
            // at the contact point: a rolling sphere's surface there moves unlike its centre
            let (ra_c, rb_c) = (point - sa.world_from_body.p, point - sb.world_from_body.p);
            PointElement {
                ra: ra_c,
                rb: rb_c,
                vrel: sa.point_velocity(&ra_c) - sb.point_velocity(&rb_c),
                ..normal
            }
            .add_friction(fr, loads, da, db);
        }
        out[0] = fmag;
        out[1] = depth * 1e3;
        out[2] = point.x * 1e3;
        out[3] = point.y * 1e3;
        out[4] = point.z * 1e3;
    }
}
