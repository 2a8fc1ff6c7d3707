//! Implicit forward dynamics: variable-step BDF2 (BDF1 for the first step) on the free
//! bodies' increments, with the constraints enforced at position level (index 3) by Lagrange
//! multipliers, and Newton with the analytic Jacobians.
//!
//! In the chart at q_n (increments Δ from q_n, ξ = q_{n−1} ⊖ q_n), with ω = h/h_{n−1}:
//!
//! ```text
//!     v_{n+1} = a₀ Δ + a₂ ξ,     a_{n+1} = a₀ v_{n+1} + a₁ v_n + a₂ v_{n−1}
//!     a₀ = (1 + 2ω)/((1 + ω) h),  a₁ = −(1 + ω)/h,  a₂ = ω²/((1 + ω) h)
//!     M a_{n+1} + ω × (I ω) − Q(q_{n+1}, v_{n+1}) − Gᵀλ = 0,    g(q_{n+1}) = 0
//! ```
//!
//! Newton matrix `[a₀² M − K − a₀ D, −Gᵀ; G, 0]`, factored at a step's first iterate and
//! kept (simplified Newton, the loads' Jacobian not evaluated) while each correction is at
//! most [`KEEP_CONTRACTION`] of the one before; after a slower one the next iterate refactors
//! it at its own state.
//!
//! The elements' auxiliary ODE states z (a controller's integral; ż = r(q, v, z, t)) take the
//! same BDF2, `ż_{n+1} = a₀ ζ + a₂ ξ_z` with ζ = z_{n+1} − z_n and ξ_z = z_{n−1} − z_n, and
//! are solved inside the same Newton — not lagged, which a stiff integral gain would hold to
//! tiny steps — with the matrix bordered by their blocks:
//!
//! ```text
//!     [ a₀² M − K − a₀ D    −∂Q/∂z              −Gᵀ ]
//!     [ −∂r/∂Δ − a₀ ∂r/∂v    a₀ I − ∂r/∂z        0  ]
//!     [ G                    0                   0  ]
//! ```
//!
//! and their local error and Newton corrections weighed by their own tolerances.
//!
//! BDF2 is A-stable and L-stable, so the thesis's stiff, heavily damped contact runs at
//! millisecond steps. The local error is
//! estimated from the difference between the corrector and a quadratic predictor, weighted by
//! `atol_m` / `atol_rad`; a step is accepted when that estimate is ≤ 1 and the next step is
//! scaled by `0.9 err^(−1/3)` within [0.2, 2]. Steps land exactly on the requested output
//! times.

use crate::budget::MAX_INTEGRATOR_STEPS;
use crate::error::{Error, Result};
use crate::math::{log_so3, Vec3};
use crate::mech::{BodyState, EvalOptions, Loads, System, Workspace};
use nalgebra::{DMatrix, DVector};

/// The contraction (a correction's size over the previous one's) up to which a step's Newton
/// keeps its factored matrix.
const KEEP_CONTRACTION: f64 = 0.3;

/// Newton stops when its remaining error is estimated below this fraction of the step's
/// position and rotation tolerances (Hairer & Wanner take 0.01–0.1; their RADAU5 0.03). In the
/// TKA flexion 1e-2 instead of 1e-4 saves the third iteration of most steps (7 181 → 5 888
/// evaluations) and leaves every force within 0.01 N of a run at a 30 times tighter step
/// tolerance, without stiction; with the thesis's stiction the forces move by up to 0.11 N
/// from the former setting's (a stick–slip path defined only to several newtons:
/// docs/validation.md).
const NEWTON_TOL: f64 = 1e-2;

/// Integrator settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DynamicOptions {
    /// Absolute position tolerance per step (m).
    pub atol_m: f64,
    /// Absolute rotation tolerance per step (rad).
    pub atol_rad: f64,
    /// First step (s).
    pub h_initial: f64,
    /// Largest step (s).
    pub h_max: f64,
    /// Smallest step before giving up (s).
    pub h_min: f64,
    /// Newton iterations per step.
    pub max_newton: usize,
    /// Steps (accepted and rejected) a run may take before it stops with an error
    /// (default [`MAX_INTEGRATOR_STEPS`]).
    pub max_steps: u64,
}

impl Default for DynamicOptions {
    fn default() -> Self {
        // 3e-7 m: against a 1e-8 m run of the TKA flexion as close as 1e-7 m (0.02 N without
        // stiction; with the thesis's stiction the stick–slip path, not the step error, sets
        // the difference; docs/validation.md), in 20 % fewer steps
        DynamicOptions {
            atol_m: 3e-7,
            atol_rad: 3e-6,
            h_initial: 1e-6,
            h_max: 5e-3,
            h_min: 1e-9,
            max_newton: 30,
            max_steps: MAX_INTEGRATOR_STEPS,
        }
    }
}

/// Statistics of an integration.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DynamicReport {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected steps (error or Newton failure).
    pub rejected: usize,
    /// Newton iterations in all.
    pub newton_iterations: usize,
    /// Smallest accepted step (s).
    pub h_min_used: f64,
}

/// A BDF2 integration: its state, buffers and the run's [`Workspace`] (the elements' warm
/// starts), which it passes to every evaluation.
pub struct Integrator {
    workspace: Workspace,
    /// Current time (s).
    pub t: f64,
    /// Current states.
    pub states: Vec<BodyState>,
    prev: Option<(Vec<BodyState>, f64)>,
    h: f64,
    /// Settings.
    pub options: DynamicOptions,
    loads: Loads,
    /// Element outputs at the current state.
    pub outputs: Vec<f64>,
    lambda: DVector<f64>,
    /// The auxiliary ODE states at the current time ([`crate::force::ForceElement::aux_count`]).
    pub aux: DVector<f64>,
    /// Their error tolerances per step.
    aux_atol: DVector<f64>,
    /// Their values at the previous step (with `prev`).
    aux_prev: Option<DVector<f64>>,
    /// Their rates at the current state (the accepted step's last Newton iterate, or the
    /// start's evaluation): the predictor's slope. A rejected trial leaves the loads' rates
    /// its own, not the state's.
    aux_rate: DVector<f64>,
    /// Statistics.
    pub report: DynamicReport,
    /// The body whose generalised force was last found non-finite, if any.
    nonfinite: Option<String>,
}

/// The first free body with a non-finite entry among its six of `v` (a residual or a Newton
/// step, the bodies' dofs first), as `body '<name>'`.
fn nonfinite_body(sys: &System, v: &DVector<f64>) -> Option<String> {
    sys.bodies
        .iter()
        .find(|b| b.dof.is_some_and(|o| (0..6).any(|k| !v[o + k].is_finite())))
        .map(|b| format!("body '{}'", b.name))
}

impl Integrator {
    /// Starts at time `t0` from `states` (velocities included), with a fresh workspace.
    pub fn new(
        sys: &System,
        t0: f64,
        states: Vec<BodyState>,
        options: DynamicOptions,
    ) -> Integrator {
        Self::with_workspace(sys, t0, states, options, Workspace::new(sys))
    }

    /// As [`Integrator::new`], going on with a run's `workspace` (e.g. the static solve's that
    /// found `states`).
    pub fn with_workspace(
        sys: &System,
        t0: f64,
        mut states: Vec<BodyState>,
        options: DynamicOptions,
        workspace: Workspace,
    ) -> Integrator {
        sys.prescribe(&mut states, t0);
        let (aux, aux_atol) = sys.aux_initial();
        let mut it = Integrator {
            workspace,
            t: t0,
            states,
            prev: None,
            h: options.h_initial,
            options,
            loads: Loads::with_aux(sys.ndof, sys.naux(), true),
            outputs: vec![0.0; *sys.output_offsets.last().unwrap_or(&0)],
            lambda: DVector::zeros(sys.constraint_count()),
            aux_rate: DVector::zeros(aux.len()),
            aux,
            aux_atol,
            aux_prev: None,
            report: DynamicReport {
                h_min_used: f64::INFINITY,
                ..Default::default()
            },
            nonfinite: None,
        };
        let (s, z) = (it.states.clone(), it.aux.clone());
        sys.evaluate_with_aux(
            &mut it.workspace,
            &s,
            z.as_slice(),
            EvalOptions::DYNAMIC.at(it.t),
            &mut it.loads,
            &mut it.outputs,
        );
        it.aux_rate = it.loads.aux_rate.clone();
        it
    }

    /// `(current state) => (loads, outputs)`, with the integration's warm starts.
    pub fn evaluate_current(&mut self, sys: &System, loads: &mut Loads, outputs: &mut [f64]) {
        sys.evaluate_with_aux(
            &mut self.workspace,
            &self.states,
            self.aux.as_slice(),
            EvalOptions::DYNAMIC.at(self.t),
            loads,
            outputs,
        );
    }

    /// Integrates up to `t_end` exactly; `scenario` names errors. The loads and outputs are
    /// then those of the state at `t_end` (between steps they are the last Newton iterate's).
    pub fn advance_to(&mut self, sys: &System, t_end: f64, scenario: &str) -> Result<()> {
        let before = self.t;
        while self.t < t_end - 1e-12 {
            let taken = (self.report.steps + self.report.rejected) as u64;
            if taken >= self.options.max_steps {
                return Err(Error::Convergence {
                    scenario: scenario.into(),
                    at: format!("t = {:.6} s", self.t),
                    residual: f64::NAN,
                    iterations: self.report.newton_iterations,
                    detail: format!(
                        "{taken} integrator steps, the most a run may take, reached {:.6} s of {:.6} s (the smallest step was {:.1e} s)",
                        self.t, t_end, self.report.h_min_used
                    ),
                });
            }
            let h = self.h.min(t_end - self.t).min(self.options.h_max);
            match self.try_step(sys, h) {
                Ok(Some(err)) => {
                    self.report.steps += 1;
                    self.report.h_min_used = self.report.h_min_used.min(h);
                    let f = (0.9 * err.max(1e-10).powf(-1.0 / 3.0)).clamp(0.2, 2.0);
                    // a step clipped to land on t_end does not shrink the next one
                    self.h = self.h.max(h) * f;
                    sys.check_finite(
                        scenario,
                        &format!("t = {:.6} s", self.t),
                        &self.states,
                        &self.outputs,
                    )?;
                }
                Ok(None) | Err(_) => {
                    self.report.rejected += 1;
                    self.h = h * 0.25;
                    if self.h < self.options.h_min {
                        if let Some(body) = self.nonfinite.take() {
                            return Err(Error::NonFinite {
                                scenario: scenario.into(),
                                at: format!("t = {:.6} s", self.t),
                                body,
                                what:
                                    "generalised force or its Jacobian (at every step size tried)"
                                        .into(),
                            });
                        }
                        return Err(Error::Convergence {
                            scenario: scenario.into(),
                            at: format!("t = {:.6} s", self.t),
                            residual: f64::NAN,
                            iterations: self.report.newton_iterations,
                            detail: format!("step size fell below {:.1e} s", self.options.h_min),
                        });
                    }
                }
            }
        }
        if self.t != before {
            let (s, z) = (self.states.clone(), self.aux.clone());
            sys.evaluate_with_aux(
                &mut self.workspace,
                &s,
                z.as_slice(),
                EvalOptions::DYNAMIC.at(self.t),
                &mut self.loads,
                &mut self.outputs,
            );
            self.aux_rate = self.loads.aux_rate.clone();
        }
        Ok(())
    }

    fn mass_times(sys: &System, states: &[BodyState], acc: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(sys.ndof);
        for (b, s) in sys.bodies.iter().zip(states) {
            if let Some(o) = b.dof {
                let iw = s.world_from_body.r * b.inertia_kg_m2 * s.world_from_body.r.transpose();
                let alpha = Vec3::new(acc[o + 3], acc[o + 4], acc[o + 5]);
                let tq = iw * alpha + s.w.cross(&(iw * s.w));
                for k in 0..3 {
                    out[o + k] = b.mass_kg * acc[o + k];
                    out[o + 3 + k] = tq[k];
                }
            }
        }
        out
    }

    /// One step of size h: `Ok(Some(err))` accepted, `Ok(None)` rejected by the error test.
    fn try_step(&mut self, sys: &System, h: f64) -> Result<Option<f64>> {
        let n = sys.ndof;
        let m = sys.constraint_count();
        let v_n = sys.velocities(&self.states);
        let (a0, a1, a2, xi, v_prev, h_prev) = match &self.prev {
            Some((ps, hp)) => {
                let w = h / hp;
                let xi = sys.difference(ps, &self.states);
                (
                    (1.0 + 2.0 * w) / ((1.0 + w) * h),
                    -(1.0 + w) / h,
                    w * w / ((1.0 + w) * h),
                    xi,
                    sys.velocities(ps),
                    *hp,
                )
            }
            None => (
                1.0 / h,
                -1.0 / h,
                0.0,
                DVector::zeros(n),
                DVector::zeros(n),
                h,
            ),
        };
        // predictor: quadratic through q_{n−1}, q_n with slope v_n (linear on the first step)
        let pred = if self.prev.is_some() {
            let c = (&xi + &v_n * h_prev) / (h_prev * h_prev);
            &v_n * h + c * (h * h)
        } else {
            &v_n * h
        };
        // the auxiliary states by the same BDF2: ż_{n+1} = a₀ ζ + a₂ ξ_z, ζ = z_{n+1} − z_n,
        // ξ_z = z_{n−1} − z_n, their rate at n the accepted state's
        let na = sys.naux();
        let (xi_z, zdot_n) = (
            match &self.aux_prev {
                Some(zp) if self.prev.is_some() => zp - &self.aux,
                _ => DVector::zeros(na),
            },
            self.aux_rate.clone(),
        );
        let pred_z = if self.prev.is_some() {
            let c = (&xi_z + &zdot_n * h_prev) / (h_prev * h_prev);
            &zdot_n * h + c * (h * h)
        } else {
            &zdot_n * h
        };
        let mut zeta = pred_z.clone();
        let t1 = self.t + h;
        let mut base = self.states.clone();
        sys.prescribe(&mut base, t1);
        let mut delta = pred.clone();
        let mut lambda = self.lambda.clone();
        let mut g = DVector::zeros(m);
        let mut gj = DMatrix::zeros(m, n);
        let mut converged = false;
        let mut last_size: Option<f64> = None;
        let mut trial = base.clone();
        let mass_scale = sys
            .bodies
            .iter()
            .filter(|b| b.dof.is_some())
            .map(|b| b.mass_kg)
            .fold(1e-6, f64::max);
        // the iteration matrix's factors, kept while Newton contracts fast (simplified Newton:
        // the loads' Jacobian is then not evaluated)
        let mut lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>> = None;
        for _ in 0..self.options.max_newton {
            self.report.newton_iterations += 1;
            trial = sys.moved(&base, &delta);
            let v1 = &delta * a0 + &xi * a2;
            sys.set_velocities(&mut trial, &v1);
            let z1 = &self.aux + &zeta;
            self.loads.want_jacobian = lu.is_none();
            sys.evaluate_with_aux(
                &mut self.workspace,
                &trial,
                z1.as_slice(),
                EvalOptions::DYNAMIC.at(t1),
                &mut self.loads,
                &mut self.outputs,
            );
            self.loads.want_jacobian = true;
            let acc = &v1 * a0 + &v_n * a1 + &v_prev * a2;
            let mut r = Self::mass_times(sys, &trial, &acc) - &self.loads.q;
            // the auxiliary states' residual: BDF2's rate less the elements'
            let r_z = &zeta * a0 + &xi_z * a2 - &self.loads.aux_rate;
            if m > 0 {
                sys.constraints_eval(&trial, &mut g, &mut gj);
                r -= gj.transpose() * &lambda;
            }
            if !r_z.iter().all(|x| x.is_finite()) {
                self.nonfinite = Some("an auxiliary state's rate".into());
                return Ok(None);
            }
            if !r.iter().all(|x| x.is_finite()) {
                self.nonfinite = nonfinite_body(sys, &r);
                return Ok(None);
            }
            // constraint rows scaled by s (λ = s λ') to balance the a₀² M block
            let s = a0 * a0 * mass_scale;
            if lu.is_none() {
                lu = Some(self.newton_matrix(sys, &trial, a0, s, na, &gj).lu());
            }
            let rhs = Self::newton_rhs(&r, &r_z, &g, s);
            let Some(sol) = lu.as_ref().and_then(|f| f.solve(&rhs)) else {
                return Ok(None);
            };
            // a non-finite Jacobian with a finite residual gives a non-finite step, which the
            // sizes below (maxima, which pass over NaN) would take for a converged one
            if !sol.iter().all(|x| x.is_finite()) {
                self.nonfinite =
                    nonfinite_body(sys, &sol).or_else(|| Some("an auxiliary state".into()));
                return Ok(None);
            }
            let dd = sol.rows(0, n).into_owned();
            delta += &dd;
            let dz = sol.rows(n, na).into_owned();
            zeta += &dz;
            if m > 0 {
                lambda += sol.rows(n + na, m) * s;
            }
            // the correction in units of the step tolerance; Newton has converged when the
            // error left after it, estimated from the contraction rate θ = ‖dd_k‖/‖dd_{k−1}‖
            // as θ/(1 − θ)·‖dd_k‖ (Hairer & Wanner, IV.8), or the correction itself is below
            // `NEWTON_TOL` of the tolerance
            let size = self.correction_size(sys, &dd).max(self.aux_size(&dz, 1.0));
            let left = match last_size {
                Some(prev) if size < prev => size * size / (prev - size),
                _ => size,
            };
            // a slow contraction: the next iteration refactors at its own state
            if last_size.is_some_and(|prev| size > KEEP_CONTRACTION * prev) {
                lu = None;
            }
            last_size = Some(size);
            if left < NEWTON_TOL {
                converged = true;
                trial = sys.moved(&base, &delta);
                let v1 = &delta * a0 + &xi * a2;
                sys.set_velocities(&mut trial, &v1);
                break;
            }
        }
        if !converged {
            return Ok(None);
        }
        let err = self
            .error_estimate(sys, &delta, &pred)
            .max(self.aux_size(&(&zeta - &pred_z), 3.0));
        if err.is_nan() || err > 1.0 {
            return Ok(None);
        }
        // the loads stay the last iterate's (the update after it is within the Newton
        // tolerance): `advance_to` evaluates the state it stops at
        self.prev = Some((std::mem::replace(&mut self.states, trial), h));
        let z1 = &self.aux + &zeta;
        self.aux_prev = Some(std::mem::replace(&mut self.aux, z1));
        self.aux_rate = self.loads.aux_rate.clone();
        self.lambda = lambda;
        self.t = t1;
        Ok(Some(err))
    }

    /// The Newton matrix at `trial` (see the module doc): the mass, the loads' Jacobian, the
    /// auxiliary states' blocks and the constraint rows scaled by `s`.
    fn newton_matrix(
        &self,
        sys: &System,
        trial: &[BodyState],
        a0: f64,
        s: f64,
        na: usize,
        gj: &DMatrix<f64>,
    ) -> DMatrix<f64> {
        let (n, m) = (sys.ndof, gj.nrows());
        let mut a = DMatrix::zeros(n + na + m, n + na + m);
        for (b, st) in sys.bodies.iter().zip(trial) {
            if let Some(o) = b.dof {
                let iw = st.world_from_body.r * b.inertia_kg_m2 * st.world_from_body.r.transpose();
                for k in 0..3 {
                    a[(o + k, o + k)] += a0 * a0 * b.mass_kg;
                    for l in 0..3 {
                        a[(o + 3 + k, o + 3 + l)] += a0 * a0 * iw[(k, l)];
                    }
                }
            }
        }
        {
            let mut top = a.view_mut((0, 0), (n, n));
            top -= &self.loads.k;
            top -= &self.loads.d * a0;
        }
        // the auxiliary states' rows and columns: ∂r/∂z = −∂Q/∂z; their own rows
        // a₀ I − ∂ż/∂z and −(∂ż/∂Δ + a₀ ∂ż/∂v)
        if na > 0 {
            let l = &self.loads;
            a.view_mut((0, n), (n, na)).copy_from(&(-&l.q_z));
            a.view_mut((n, 0), (na, n))
                .copy_from(&(-(&l.aux_q + &l.aux_v * a0)));
            let mut zz = a.view_mut((n, n), (na, na));
            zz -= &l.aux_z;
            for k in 0..na {
                zz[(k, k)] += a0;
            }
        }
        if m > 0 {
            a.view_mut((0, n + na), (n, m))
                .copy_from(&(-gj.transpose() * s));
            a.view_mut((n + na, 0), (m, n)).copy_from(&(gj * s));
        }
        a
    }

    /// The Newton right-hand side: −(r, r_z, s g).
    fn newton_rhs(r: &DVector<f64>, r_z: &DVector<f64>, g: &DVector<f64>, s: f64) -> DVector<f64> {
        let (n, na, m) = (r.len(), r_z.len(), g.len());
        let mut rhs = DVector::zeros(n + na + m);
        rhs.rows_mut(0, n).copy_from(&(-r));
        if na > 0 {
            rhs.rows_mut(n, na).copy_from(&(-r_z));
        }
        if m > 0 {
            rhs.rows_mut(n + na, m).copy_from(&(-g * s));
        }
        rhs
    }

    /// A Newton correction's size in units of the step tolerances (its largest translation
    /// over `atol_m`, rotation over `atol_rad`).
    fn correction_size(&self, sys: &System, dd: &DVector<f64>) -> f64 {
        sys.bodies
            .iter()
            .filter_map(|b| b.dof)
            .fold(0.0f64, |acc, o| {
                (0..3).fold(acc, |a, k| {
                    a.max(dd[o + k].abs() / self.options.atol_m)
                        .max(dd[o + 3 + k].abs() / self.options.atol_rad)
                })
            })
    }

    /// The largest of `dz`'s entries over `div` times their tolerances (0 without auxiliary
    /// states).
    fn aux_size(&self, dz: &DVector<f64>, div: f64) -> f64 {
        dz.iter()
            .zip(self.aux_atol.iter())
            .fold(0.0f64, |m, (d, t)| m.max(d.abs() / div / t))
    }

    /// The local error estimate: the corrector's distance from the predictor, a third of it,
    /// in units of the step tolerances.
    fn error_estimate(&self, sys: &System, delta: &DVector<f64>, pred: &DVector<f64>) -> f64 {
        let mut err: f64 = 0.0;
        for b in &sys.bodies {
            if let Some(o) = b.dof {
                for k in 0..3 {
                    err = err.max((delta[o + k] - pred[o + k]).abs() / 3.0 / self.options.atol_m);
                    err = err.max(
                        (delta[o + 3 + k] - pred[o + 3 + k]).abs() / 3.0 / self.options.atol_rad,
                    );
                }
            }
        }
        err
    }

    /// Kinetic energy of the free bodies (J).
    pub fn kinetic_energy(&self, sys: &System) -> f64 {
        sys.bodies
            .iter()
            .zip(&self.states)
            .filter(|(b, _)| b.dof.is_some())
            .map(|(b, s)| {
                let iw = s.world_from_body.r * b.inertia_kg_m2 * s.world_from_body.r.transpose();
                0.5 * b.mass_kg * s.v.norm_squared() + 0.5 * s.w.dot(&(iw * s.w))
            })
            .sum()
    }

    /// Potential energy of the conservative elements at the current state (J).
    pub fn potential_energy(&self) -> f64 {
        self.loads.energy
    }

    /// Constraint residual norm at the current state.
    pub fn constraint_violation(&self, sys: &System) -> f64 {
        let m = sys.constraint_count();
        let mut g = DVector::zeros(m);
        let mut gj = DMatrix::zeros(m, sys.ndof);
        sys.constraints_eval(&self.states, &mut g, &mut gj);
        g.amax()
    }
}

/// Rotation angle between two rotation matrices (rad), for reporting.
pub fn rotation_between(a: &crate::math::Mat3, b: &crate::math::Mat3) -> f64 {
    log_so3(&(a * b.transpose())).norm()
}
