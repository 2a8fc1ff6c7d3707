//! A constant load fixed in a body: a force along an axis of it at a point of it, and a moment
//! about the same axis — a tensioner's paddle pushing the tibia away from the femur, or the
//! stress test's coronal moment:
//!
//! ```text
//!     f = F R a,   at r = R p (lever from the centre of mass);   τ = r × f + M R a
//!     ∂f/∂δθ = −[f]×,   ∂τ/∂δθ = −[τ]×
//! ```
//!
//! with `a` the unit axis and `p` the point in the body's centre-of-mass frame, `R` the body's
//! orientation, `F` the force (N) and `M` the moment (N·m, right-handed about `a`). Everything
//! turns with the body, hence its stiffness; nothing depends on the position (no
//! translational stiffness), and no potential is counted.

use super::{Category, EvalContext, ForceElement};
use crate::math::{skew, Vec3};
use crate::mech::{BodyId, Loads, Scratch};

/// A constant, body-fixed force at a body-fixed point and moment about the same axis.
#[derive(Debug, Clone)]
pub struct BodyForce {
    /// Name (e.g. `distraction_medial`).
    pub name: String,
    /// The body it acts on.
    pub body: BodyId,
    /// The unit axis in the body's centre-of-mass frame.
    pub axis: Vec3,
    /// The force's point of application in the body's centre-of-mass frame (m).
    pub point: Vec3,
    /// The force along the axis (N).
    pub force_n: f64,
    /// The moment about the axis (N·m).
    pub moment_nm: f64,
}

impl ForceElement for BodyForce {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::External
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["force_N", "moment_Nm"]
    }
    fn eval(&self, ctx: &EvalContext, _scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        out[0] = self.force_n;
        out[1] = self.moment_nm;
        let Some(o) = ctx.bodies[self.body].dof else {
            return;
        };
        let r = ctx.states[self.body].world_from_body.r;
        let along = r * self.axis;
        let f = self.force_n * along;
        let tau = (r * self.point).cross(&f) + self.moment_nm * along;
        for i in 0..3 {
            loads.q[o + i] += f[i];
            loads.q[o + 3 + i] += tau[i];
        }
        if loads.want_jacobian {
            let (kf, kt) = (-skew(&f), -skew(&tau));
            for i in 0..3 {
                for j in 0..3 {
                    loads.k[(o + i, o + 3 + j)] += kf[(i, j)];
                    loads.k[(o + 3 + i, o + 3 + j)] += kt[(i, j)];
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

    /// The force is F R a with the moment of its lever R p, plus M R a; the stiffness matches
    /// central differences of the generalised force — for a force alone, a moment alone and
    /// both.
    #[test]
    fn the_load_and_its_lever_turn_with_the_body() {
        let (axis, point) = (
            Vec3::new(0.1, -1.0, 0.2).normalize(),
            Vec3::new(0.01, 0.03, -0.02),
        );
        for (force_n, moment_nm) in [(100.0, 0.0), (0.0, 10.0), (100.0, -10.0)] {
            let body = Body {
                name: "tibia".into(),
                mass_kg: 1.0,
                inertia_kg_m2: crate::math::Mat3::identity() * 0.01,
                motion: Motion::Free,
                dof: None,
            };
            let sys = System::new(
                vec![body],
                vec![Box::new(BodyForce {
                    name: "d".into(),
                    body: BodyId(0),
                    axis,
                    point,
                    force_n,
                    moment_nm,
                })],
                vec![],
            );
            let r = exp_so3(&Vec3::new(0.3, -0.2, 0.5));
            let states = vec![BodyState::at_rest(Pose {
                r,
                p: Vec3::new(0.1, 0.0, 0.0),
            })];
            let mut ws = Workspace::new(&sys);
            let mut out = vec![0.0; 2];
            let mut eval = |s: &[BodyState], jac: bool| {
                let mut l = Loads::new(6, jac);
                sys.evaluate(&mut ws, s, EvalOptions::QUASI_STATIC, &mut l, &mut out);
                l
            };
            let l = eval(&states, true);
            let f = force_n * (r * axis);
            let tau = (r * point).cross(&f) + moment_nm * (r * axis);
            for i in 0..3 {
                assert!((l.q[i] - f[i]).abs() < 1e-12 && (l.q[3 + i] - tau[i]).abs() < 1e-12);
            }
            let h = 1e-7;
            for j in 0..6 {
                let mut dx = DVector::zeros(6);
                dx[j] = h;
                let (p, m) = (
                    eval(&sys.moved(&states, &dx), false),
                    eval(&sys.moved(&states, &(-dx)), false),
                );
                let off = ((&p.q - &m.q) / (2.0 * h) - l.k.column(j)).amax();
                assert!(off < 1e-6, "F {force_n} M {moment_nm} column {j}: {off}");
            }
        }
    }
}
