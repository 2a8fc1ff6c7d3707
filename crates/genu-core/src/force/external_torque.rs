//! A constant moment applied to a body about an axis fixed in it — the clinical varus/valgus
//! stress test's coronal moment on the tibia:
//!
//! ```text
//!     τ = M R a,        ∂τ/∂δθ = −[τ]×
//! ```
//!
//! with `a` the unit axis in the body's frame, `R` the body's orientation and `M` the moment
//! (N·m, right-handed about `a`). The moment turns with the body, hence its stiffness; it does
//! no work along a path that returns (no potential is counted: the quasi-static solver's line
//! search sees the residual).

use super::{Category, EvalContext, ForceElement};
use crate::math::{skew, Vec3};
use crate::mech::{BodyId, Loads, Scratch};

/// A constant moment about a body-fixed axis.
#[derive(Debug, Clone)]
pub struct ExternalTorque {
    /// Name (e.g. `stress_moment`).
    pub name: String,
    /// The body it acts on.
    pub body: BodyId,
    /// The unit axis in the body's centre-of-mass frame.
    pub axis: Vec3,
    /// The moment about it (N·m).
    pub moment_nm: f64,
}

impl ForceElement for ExternalTorque {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::External
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["moment_Nm"]
    }
    fn eval(&self, ctx: &EvalContext, _scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        out[0] = self.moment_nm;
        let Some(o) = ctx.bodies[self.body].dof else {
            return;
        };
        let tau = self.moment_nm * (ctx.states[self.body].world_from_body.r * self.axis);
        for i in 0..3 {
            loads.q[o + 3 + i] += tau[i];
        }
        if loads.want_jacobian {
            let k = -skew(&tau);
            for i in 0..3 {
                for j in 0..3 {
                    loads.k[(o + 3 + i, o + 3 + j)] += k[(i, j)];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::exp_so3;
    use crate::mech::{Body, BodyState, EvalOptions, Motion, Pose, System, Workspace};
    use nalgebra::DVector;

    /// The moment is M R a on the body's rotational rows, nothing on its translation; its
    /// stiffness matches central differences of the generalised force.
    #[test]
    fn the_moment_turns_with_its_body() {
        let body = Body {
            name: "tibia".into(),
            mass_kg: 1.0,
            inertia_kg_m2: crate::math::Mat3::identity() * 0.01,
            motion: Motion::Free,
            dof: None,
        };
        let axis = Vec3::new(1.0, 0.2, -0.1).normalize();
        let sys = System::new(
            vec![body],
            vec![Box::new(ExternalTorque {
                name: "m".into(),
                body: BodyId(0),
                axis,
                moment_nm: 10.0,
            })],
            vec![],
        );
        let r = exp_so3(&Vec3::new(0.3, -0.2, 0.5));
        let states = vec![BodyState::at_rest(Pose {
            r,
            p: Vec3::new(0.1, 0.0, 0.0),
        })];
        let mut ws = Workspace::new(&sys);
        let mut out = vec![0.0];
        let mut eval = |s: &[BodyState], jac: bool| {
            let mut l = Loads::new(6, jac);
            sys.evaluate(&mut ws, s, EvalOptions::QUASI_STATIC, &mut l, &mut out);
            l
        };
        let l = eval(&states, true);
        let tau = 10.0 * (r * axis);
        for i in 0..3 {
            assert_eq!(l.q[i], 0.0);
            assert!((l.q[3 + i] - tau[i]).abs() < 1e-15);
        }
        let h = 1e-7;
        for j in 0..6 {
            let mut dx = DVector::zeros(6);
            dx[j] = h;
            let (p, m) = (
                eval(&sys.moved(&states, &dx), false),
                eval(&sys.moved(&states, &(-dx)), false),
            );
            let fd = (&p.q - &m.q) / (2.0 * h);
            assert!((fd - l.k.column(j)).amax() < 1e-7, "column {j}");
        }
    }
}
