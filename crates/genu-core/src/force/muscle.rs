//! A muscle group driven by one controller (thesis §2.4, Table 8): each muscle a tension-only
//! actuator along its path (origin → via points → insertion, straight segments, one of which
//! may wrap over an obstacle: [`super::path::PathState`]), its tension a
//! share of the controller's force by its cross-section,
//!
//! ```text
//!     T_i = f × PCSA_i / PCSA_ref,     f = clamp(PID(e, ė, I), 0.01 F_max, F_max),
//!     F_max = PCSA_ref × 1 MPa,        İ = e (0 while clamped)
//! ```
//!
//! (the thesis's quadriceps: PCSA_ref = 2147 mm², the four heads' mean), so each muscle's
//! tension lies within [0.01, 1] × PCSA_i × 1 MPa. Outputs: the PID's error, force and clamping,
//! `wrap_N` (the magnitude of the force the tendons put on their wrapping obstacles, summed as
//! vectors: the tendon–femur force) and each muscle's tension. The integral I is the group's auxiliary ODE
//! state ([`ForceElement::aux_count`]). The tension acts on each path point along its
//! segments, −T ∂l/∂x_k, as a ligament's does. Jacobian: the path's geometric stiffness
//! −T ∂²l/∂x² (the ligament's with dT/dl = 0), and the tension's dependence on the sensor body
//! (K and D through ∂f/∂(δp, δθ), ∂f/∂(v, ω)) and on I (∂Q/∂z); the integral's rate depends on
//! the sensor's position ([`Controller`]).

use super::path::{PathPoint, PathState, Wrap};
use super::{Attachment, Category, EvalContext, ForceElement};
use crate::control::controller::{ControlOutput, Controller};
use crate::geometry::wrap::WrapHint;
use crate::mech::loads::Block6;
use crate::mech::{Loads, Scratch};

/// One muscle of a group.
#[derive(Debug, Clone)]
pub struct Muscle {
    /// Name (e.g. `vmed`).
    pub name: String,
    /// Origin, via points, insertion.
    pub path: Vec<Attachment>,
    /// A segment wrapping over an obstacle, if any.
    pub wrap: Option<Wrap>,
    /// Physiological cross-section (mm²).
    pub pcsa_mm2: f64,
}

/// Muscles sharing one controller's force by their cross-sections.
#[derive(Debug, Clone)]
pub struct MuscleGroup {
    /// Name (e.g. `quadriceps`).
    pub name: String,
    /// The controller (its output range F_max = PCSA_ref × 1 MPa).
    pub controller: Controller,
    /// The cross-section the controller's force is for (mm²).
    pub pcsa_ref_mm2: f64,
    /// The muscles.
    pub muscles: Vec<Muscle>,
}

impl MuscleGroup {
    /// Adds muscle `m`'s loads at its `share` of the controller's output `co` (its tension
    /// t = share × F), its wrap warm-started from `hint`; returns the force its tendon puts
    /// on its wrapping obstacle (world, N; 0 without one).
    fn add_muscle(
        &self,
        ctx: &EvalContext,
        m: &Muscle,
        share: f64,
        co: &ControlOutput,
        loads: &mut Loads,
        hint: &mut WrapHint,
    ) -> crate::math::Vec3 {
        let t = co.pid.force_n * share;
        let pts: Vec<PathPoint> = m.path.iter().map(|a| ctx.point(a)).collect();
        let path = PathState::new_from(ctx, &pts, m.wrap.as_ref(), hint);
        path.add_tension(loads, &pts, t);
        let on_obstacle: crate::math::Vec3 = path
            .unit_forces(&pts)
            .iter()
            .skip(pts.len())
            .map(|u| t * u.2)
            .sum();
        if !loads.want_jacobian {
            return on_obstacle;
        }
        // the path's geometric stiffness: the tension does not depend on the length
        path.add_jacobian(loads, &pts, t);
        // the tension's dependence on the sensor body and on the integral, through every
        // application of the path's forces (the obstacle's reactions included)
        let z = ctx.aux_base;
        let with_z = loads.has_aux(z + 1, true);
        for (dof, lever, unit) in path.unit_forces(&pts) {
            let Some(a) = dof else { continue };
            let g = Block6::lever(&(share * unit), &lever);
            for (al, ga) in g.iter().enumerate() {
                if let Some(s) = co.dof {
                    for b in 0..6 {
                        loads.k[(a + al, s + b)] += ga * co.df_dq[b];
                        loads.d[(a + al, s + b)] += ga * co.df_dv[b];
                    }
                }
                if with_z {
                    loads.q_z[(a + al, z)] += ga * co.df_di;
                }
            }
        }
        on_obstacle
    }
}

impl ForceElement for MuscleGroup {
    fn name(&self) -> &str {
        &self.name
    }
    fn category(&self) -> Category {
        Category::Muscle
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["pid_error_mm", "pid_force_N", "pid_clamped", "wrap_N"]
    }
    fn output_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self.outputs().into_iter().map(str::to_string).collect();
        names.extend(self.muscles.iter().map(|m| format!("{}_N", m.name)));
        names
    }
    fn aux_count(&self) -> usize {
        1
    }
    fn aux_atol(&self) -> f64 {
        // the integral of a position error (m·s): a micrometre over a second
        1e-6
    }
    fn eval(&self, ctx: &EvalContext, scratch: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        let z = ctx.aux.first().copied().unwrap_or(0.0);
        // each muscle's wrap hint, the run's state
        let hints = scratch.get::<Vec<WrapHint>>();
        hints.resize(self.muscles.len(), WrapHint::default());
        // the auxiliary state: the integral, or in the ideal limit the force itself
        let co = match ctx.ideal_control {
            true => self.controller.evaluate_ideal(ctx, z),
            false => self.controller.evaluate(ctx, z),
        };
        let f = co.pid.force_n;
        let mut on_obstacles = crate::math::Vec3::zeros();
        for (i, m) in self.muscles.iter().enumerate() {
            let share = m.pcsa_mm2 / self.pcsa_ref_mm2;
            on_obstacles += self.add_muscle(ctx, m, share, &co, loads, &mut hints[i]);
            out[4 + i] = f * share;
        }
        out[3] = on_obstacles.norm();
        let z = ctx.aux_base;
        if loads.has_aux(z + 1, false) {
            loads.aux_rate[z] = co.integral_rate;
            if loads.has_aux(z + 1, true) {
                if let Some(s) = co.dof {
                    for b in 0..6 {
                        loads.aux_q[(z, s + b)] += co.dr_dq[b];
                    }
                }
            }
        }
        out[0] = co.error_m * 1e3;
        out[1] = f;
        out[2] = f64::from(u8::from(co.pid.clamped));
    }
}
