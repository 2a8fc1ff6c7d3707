//! Gravity: `f = m g` at each free body's centre of mass; potential `U = −m g·p`. Its
//! Jacobian is zero in centre-of-mass coordinates.

use super::{Category, EvalContext, ForceElement};
use crate::math::Vec3;
use crate::mech::Loads;

/// Uniform gravity on every body.
#[derive(Debug, Clone)]
pub struct Gravity {
    /// Acceleration of gravity (m/s², world).
    pub g: Vec3,
}

impl ForceElement for Gravity {
    fn name(&self) -> &str {
        "gravity"
    }
    fn category(&self) -> Category {
        Category::Gravity
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec![]
    }
    fn eval(
        &self,
        ctx: &EvalContext,
        _scratch: &mut crate::mech::Scratch,
        loads: &mut Loads,
        _out: &mut [f64],
    ) {
        for (b, s) in ctx.bodies.iter().zip(ctx.states) {
            if b.dof.is_some() {
                let f = b.mass_kg * self.g;
                loads.wrench(b.dof, &f, &Vec3::zeros());
                loads.energy -= f.dot(&s.world_from_body.p);
            }
        }
    }
}
