//! The system: bodies, force elements and constraints, and the one place where the loads of a
//! state are evaluated — used by every solver.

use super::body::{Body, BodyId, BodyState, Motion};
use super::joint::Constraint;
use super::loads::Loads;
use super::workspace::Workspace;
use crate::error::{Error, Result};
use crate::force::{EvalContext, ForceElement};
use crate::math::{log_so3, Vec3};
use nalgebra::{DMatrix, DVector};

/// Which dynamic effects an evaluation includes, and its time. Friction itself always acts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EvalOptions {
    /// Whether viscous damping (ligament, contact, bushing) acts; it vanishes in the
    /// quasi-static limit.
    pub damping: bool,
    /// Whether friction has its stiction peak (μ_s); without it μ rises to μ_d and stays.
    pub stiction: bool,
    /// The time of the evaluated state (s): what a time-dependent element (a controller's
    /// setpoint) reads. 0 for an evaluation outside a run's time.
    pub t: f64,
    /// Whether controllers take their ideal limit: their force is an auxiliary unknown that
    /// holds their sensor on the setpoint (the quasi-static solver's), not their law's output.
    pub ideal_control: bool,
}

impl EvalOptions {
    /// Everything on: the dynamic solver's evaluation.
    pub const DYNAMIC: EvalOptions = EvalOptions {
        damping: true,
        stiction: true,
        t: 0.0,
        ideal_control: false,
    };
    /// Damping and the stiction peak off: the quasi-static solver's default evaluation.
    pub const QUASI_STATIC: EvalOptions = EvalOptions {
        damping: false,
        stiction: false,
        t: 0.0,
        ideal_control: false,
    };

    /// The same switches at time `t` (s).
    pub fn at(self, t: f64) -> EvalOptions {
        EvalOptions { t, ..self }
    }
}

/// A multibody system.
pub struct System {
    /// Bodies (welded composites).
    pub bodies: Vec<Body>,
    /// Force elements.
    pub forces: Vec<Box<dyn ForceElement>>,
    /// Constraints.
    pub constraints: Vec<Box<dyn Constraint>>,
    /// Offsets of each element's outputs in the output vector.
    pub output_offsets: Vec<usize>,
    /// Number of degrees of freedom (6 per free body).
    pub ndof: usize,
    /// Offsets of each element's auxiliary ODE states among the system's (one more than the
    /// elements: the last is their number).
    pub aux_offsets: Vec<usize>,
    /// Per element: whether it is evaluated into loads of its own ([`super::split`]; the
    /// elements [`ForceElement::detached`] says so that have no auxiliary states).
    detached: Vec<bool>,
}

impl System {
    /// Builds the system and numbers the free bodies' degrees of freedom.
    pub fn new(
        mut bodies: Vec<Body>,
        forces: Vec<Box<dyn ForceElement>>,
        constraints: Vec<Box<dyn Constraint>>,
    ) -> System {
        let mut ndof = 0;
        for b in &mut bodies {
            b.dof = match b.motion {
                Motion::Free => {
                    ndof += 6;
                    Some(ndof - 6)
                }
                _ => None,
            };
        }
        let mut output_offsets = Vec::with_capacity(forces.len() + 1);
        let mut o = 0;
        for f in &forces {
            output_offsets.push(o);
            o += f.output_names().len();
        }
        output_offsets.push(o);
        let mut aux_offsets = Vec::with_capacity(forces.len() + 1);
        let mut a = 0;
        for f in &forces {
            aux_offsets.push(a);
            a += f.aux_count();
        }
        aux_offsets.push(a);
        let detached = forces
            .iter()
            .map(|f| f.detached(&bodies) && f.aux_count() == 0)
            .collect();
        System {
            bodies,
            forces,
            constraints,
            output_offsets,
            ndof,
            aux_offsets,
            detached,
        }
    }

    /// Whether element `i` is evaluated into loads of its own ([`super::split`]; not an
    /// element added after the system was built).
    pub fn is_detached(&self, i: usize) -> bool {
        self.detached.get(i).copied().unwrap_or(false)
    }

    /// How many elements are evaluated into loads of their own.
    pub fn detached_count(&self) -> usize {
        self.detached.iter().filter(|&&d| d).count()
    }

    /// Number of auxiliary ODE states ([`ForceElement::aux_count`], over the elements).
    pub fn naux(&self) -> usize {
        *self.aux_offsets.last().unwrap_or(&0)
    }

    /// The auxiliary states at the start of a run, and their error tolerances.
    pub fn aux_initial(&self) -> (DVector<f64>, DVector<f64>) {
        let (mut z, mut atol) = (DVector::zeros(self.naux()), DVector::zeros(self.naux()));
        for (i, f) in self.forces.iter().enumerate() {
            let o = self.aux_offsets[i];
            let initial = f.aux_initial();
            for k in 0..f.aux_count() {
                z[o + k] = initial.get(k).copied().unwrap_or(0.0);
                atol[o + k] = f.aux_atol();
            }
        }
        (z, atol)
    }

    /// Index of a body by name.
    pub fn body_index(&self, name: &str) -> Option<BodyId> {
        self.bodies.iter().position(|b| b.name == name).map(BodyId)
    }

    /// Index of a force element by name.
    pub fn force_index(&self, name: &str) -> Option<usize> {
        self.forces.iter().position(|f| f.name() == name)
    }

    /// Number of constraint equations.
    pub fn constraint_count(&self) -> usize {
        self.constraints.iter().map(|c| c.count()).sum()
    }

    /// Column names of all element outputs: `<element>_<output>`.
    pub fn output_names(&self) -> Vec<String> {
        self.forces
            .iter()
            .flat_map(|f| {
                f.output_names()
                    .into_iter()
                    .map(move |o| format!("{}_{}", f.name(), o))
            })
            .collect()
    }

    /// Sets the prescribed bodies' states for time `t`.
    pub fn prescribe(&self, states: &mut [BodyState], t: f64) {
        for (b, s) in self.bodies.iter().zip(states.iter_mut()) {
            if let Motion::Prescribed(f) = &b.motion {
                *s = f(t);
            }
        }
    }

    /// `(states, workspace) => (loads: Q, K, D, U; outputs: every element's outputs;
    /// workspace: the elements' warm starts)`, with the dynamic effects `options` switches.
    /// The system itself is never changed: everything an evaluation carries to the next is in
    /// the run's [`Workspace`], so the same states, options and workspace give the same loads
    /// bit for bit. The warm starts only make the search cheaper, with one exception: a sampled
    /// contact whose interpolated depth has two nearby maxima follows the one its warm start
    /// tracks (see [`crate::force::contact_hertz`]).
    pub fn evaluate(
        &self,
        workspace: &mut Workspace,
        states: &[BodyState],
        options: EvalOptions,
        loads: &mut Loads,
        outputs: &mut [f64],
    ) {
        self.evaluate_with_aux(workspace, states, &[], options, loads, outputs);
    }

    /// As [`System::evaluate`], with the auxiliary ODE states `aux` (all of the system's, or
    /// none: each element then reads its initial values); their rates and Jacobian blocks go
    /// into `loads` where it has room for them ([`Loads::with_aux`]).
    pub fn evaluate_with_aux(
        &self,
        workspace: &mut Workspace,
        states: &[BodyState],
        aux: &[f64],
        options: EvalOptions,
        loads: &mut Loads,
        outputs: &mut [f64],
    ) {
        loads.clear();
        workspace.fit(self.forces.len());
        workspace.fit_items(self);
        let ctx = EvalContext::new(&self.bodies, states, options);
        let with_aux = aux.len() == self.naux() && !aux.is_empty();
        // the helper's share of the detached elements goes first, with their per-run states
        let helper = workspace.helper.take();
        let mut posted = None;
        if !workspace.posted.is_empty() {
            match helper.as_ref().filter(|h| h.alive()) {
                Some(h) => {
                    let mut items = std::mem::take(&mut workspace.posted);
                    for item in &mut items {
                        item.scratch = std::mem::take(workspace.scratch(item.element));
                    }
                    h.post(states, options, loads.want_jacobian, items);
                    posted = Some(h);
                }
                // its helper gone (the workspace outlived the run's scope): the same items,
                // evaluated here, give the same numbers
                None => workspace.evaluate_here(true, self, states, options, loads.want_jacobian),
            }
        }
        // the evaluating thread's detached elements next, each into its own loads (while the
        // helper works on its share)
        workspace.evaluate_here(false, self, states, options, loads.want_jacobian);
        for (i, f) in self.forces.iter().enumerate() {
            let out = &mut outputs[self.output_offsets[i]..self.output_offsets[i + 1]];
            if self.is_detached(i) {
                // added here, in the elements' order
                if let Some(item) = workspace.own.iter().find(|it| it.element == i) {
                    loads.add_from(&item.loads);
                    out.copy_from_slice(&item.out);
                    continue;
                }
                if let Some(h) = posted.take() {
                    workspace.collect(h);
                }
                if let Some(item) = workspace.posted.iter().find(|it| it.element == i) {
                    loads.add_from(&item.loads);
                    out.copy_from_slice(&item.out);
                    continue;
                }
            }
            if with_aux && f.aux_count() > 0 {
                let (a, b) = (self.aux_offsets[i], self.aux_offsets[i + 1]);
                let own = EvalContext {
                    aux: &aux[a..b],
                    aux_base: a,
                    ..ctx
                };
                f.eval(&own, workspace.scratch(i), loads, out);
            } else {
                let own = EvalContext {
                    aux_base: self.aux_offsets[i],
                    ..ctx
                };
                f.eval(&own, workspace.scratch(i), loads, out);
            }
        }
        if let Some(h) = posted {
            workspace.collect(h);
        }
        workspace.helper = helper;
    }

    /// The least clearance (m) over the contacts at `states` (negative: the deepest
    /// penetration), `None` without contacts; see [`ForceElement::clearance`].
    pub fn clearance(&self, workspace: &mut Workspace, states: &[BodyState]) -> Option<f64> {
        let ctx = EvalContext::new(&self.bodies, states, EvalOptions::DYNAMIC);
        let mut least: Option<f64> = None;
        for (i, f) in self.forces.iter().enumerate() {
            if let Some(d) = f.clearance(&ctx, workspace.scratch(i), f64::INFINITY) {
                least = Some(least.map_or(d, |l| l.min(d)));
            }
        }
        least
    }

    /// `(states) => (g, G)`: constraint residuals and Jacobian (rows × ndof).
    pub fn constraints_eval(
        &self,
        states: &[BodyState],
        g: &mut DVector<f64>,
        jac: &mut DMatrix<f64>,
    ) {
        let ctx = EvalContext::new(&self.bodies, states, EvalOptions::DYNAMIC);
        g.fill(0.0);
        jac.fill(0.0);
        let mut row = 0;
        for c in &self.constraints {
            let n = c.count();
            c.eval(&ctx, &mut g.as_mut_slice()[row..row + n], jac, row);
            row += n;
        }
    }

    /// Applies the increment `dx` (6 per free body) to the free bodies' poses.
    pub fn moved(&self, states: &[BodyState], dx: &DVector<f64>) -> Vec<BodyState> {
        let mut out = states.to_vec();
        for (b, s) in self.bodies.iter().zip(out.iter_mut()) {
            if let Some(o) = b.dof {
                let dp = Vec3::new(dx[o], dx[o + 1], dx[o + 2]);
                let dt = Vec3::new(dx[o + 3], dx[o + 4], dx[o + 5]);
                s.world_from_body = s.world_from_body.moved(&dp, &dt);
            }
        }
        out
    }

    /// Increment from `from` to `to` (per free body: translation and rotation vector).
    pub fn difference(&self, to: &[BodyState], from: &[BodyState]) -> DVector<f64> {
        let mut d = DVector::zeros(self.ndof);
        for (i, b) in self.bodies.iter().enumerate() {
            if let Some(o) = b.dof {
                let dp = to[i].world_from_body.p - from[i].world_from_body.p;
                let dt =
                    log_so3(&(to[i].world_from_body.r * from[i].world_from_body.r.transpose()));
                for k in 0..3 {
                    d[o + k] = dp[k];
                    d[o + 3 + k] = dt[k];
                }
            }
        }
        d
    }

    /// Velocities of the free bodies as one vector.
    pub fn velocities(&self, states: &[BodyState]) -> DVector<f64> {
        let mut v = DVector::zeros(self.ndof);
        for (i, b) in self.bodies.iter().enumerate() {
            if let Some(o) = b.dof {
                for k in 0..3 {
                    v[o + k] = states[i].v[k];
                    v[o + 3 + k] = states[i].w[k];
                }
            }
        }
        v
    }

    /// Sets the free bodies' velocities from one vector.
    pub fn set_velocities(&self, states: &mut [BodyState], v: &DVector<f64>) {
        for (i, b) in self.bodies.iter().enumerate() {
            if let Some(o) = b.dof {
                states[i].v = Vec3::new(v[o], v[o + 1], v[o + 2]);
                states[i].w = Vec3::new(v[o + 3], v[o + 4], v[o + 5]);
            }
        }
    }

    /// Checks every free body's state and every output for non-finite values.
    pub fn check_finite(
        &self,
        scenario: &str,
        at: &str,
        states: &[BodyState],
        outputs: &[f64],
    ) -> Result<()> {
        // the common case at once: x · 0 is 0 for every finite x and NaN otherwise, so the sum
        // is 0 exactly when all are finite (a loop without branches); the places only on failure
        let zeros = |xs: &[f64]| xs.iter().fold(0.0, |a, x| a + x * 0.0);
        let states_zero = states.iter().fold(0.0, |a, s| {
            a + zeros(s.world_from_body.p.as_slice())
                + zeros(s.world_from_body.r.as_slice())
                + zeros(s.v.as_slice())
                + zeros(s.w.as_slice())
        });
        if states_zero == 0.0 && zeros(outputs) == 0.0 {
            return Ok(());
        }
        for (b, s) in self.bodies.iter().zip(states) {
            let ok = s
                .world_from_body
                .p
                .iter()
                .chain(s.world_from_body.r.iter())
                .chain(s.v.iter())
                .chain(s.w.iter())
                .all(|x| x.is_finite());
            if !ok {
                return Err(Error::NonFinite {
                    scenario: scenario.into(),
                    at: at.into(),
                    body: format!("body '{}'", b.name),
                    what: "pose or velocity".into(),
                });
            }
        }
        for (i, f) in self.forces.iter().enumerate() {
            let out = &outputs[self.output_offsets[i]..self.output_offsets[i + 1]];
            if let Some(k) = out.iter().position(|x| !x.is_finite()) {
                return Err(Error::NonFinite {
                    scenario: scenario.into(),
                    at: at.into(),
                    body: format!("element '{}'", f.name()),
                    what: format!("output {}", f.output_names()[k]),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::force::gravity::Gravity;
    use crate::force::Category;
    use crate::math::Mat3;
    use crate::mech::Pose;

    /// An element with two outputs and no load.
    struct Probe;
    impl ForceElement for Probe {
        fn name(&self) -> &str {
            "probe"
        }
        fn category(&self) -> Category {
            Category::Gravity
        }
        fn outputs(&self) -> Vec<&'static str> {
            vec!["first", "second"]
        }
        fn eval(
            &self,
            _ctx: &EvalContext,
            _scratch: &mut crate::mech::Scratch,
            _loads: &mut Loads,
            _out: &mut [f64],
        ) {
        }
    }

    /// The finite check passes finite values (huge ones and −0 too) and names the body or the
    /// element output holding a NaN or an infinity.
    #[test]
    fn check_finite_names_what_is_not_finite() {
        let body = |name: &str| Body {
            name: name.into(),
            mass_kg: 1.0,
            inertia_kg_m2: Mat3::identity(),
            motion: Motion::Free,
            dof: None,
        };
        let forces: Vec<Box<dyn ForceElement>> =
            vec![Box::new(Gravity { g: Vec3::zeros() }), Box::new(Probe)];
        let sys = System::new(vec![body("femur"), body("tibia")], forces, vec![]);
        let states = vec![BodyState::at_rest(Pose::identity()); 2];
        let outputs = [1e300, -0.0];
        assert!(sys.check_finite("s", "a", &states, &outputs).is_ok());
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut o = outputs;
            o[1] = bad;
            let e = sys
                .check_finite("s", "a", &states, &o)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("element 'probe'") && e.contains("output second"),
                "{e}"
            );
            let mut st = states.clone();
            st[1].w.y = bad;
            let e = sys
                .check_finite("s", "a", &st, &outputs)
                .unwrap_err()
                .to_string();
            assert!(e.contains("body 'tibia'"), "{e}");
            let mut st = states.clone();
            st[0].world_from_body.r[(2, 1)] = bad;
            let e = sys
                .check_finite("s", "a", &st, &outputs)
                .unwrap_err()
                .to_string();
            assert!(e.contains("body 'femur'"), "{e}");
        }
    }
}
