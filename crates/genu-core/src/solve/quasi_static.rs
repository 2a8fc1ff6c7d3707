//! Quasi-static equilibrium: find the free bodies' poses where the generalised forces vanish,
//! `Q(q, v) = 0`, for the prescribed bodies at time t.
//!
//! Friction sees the slip velocity the dynamic scenario would have, `v = (q − q_prev)/Δt`
//! from the previous step of the path ([`Previous`]); the Jacobian is then `K + D/Δt`.
//! Decisions (the differences to the dynamic run that the solver-agreement tolerance covers):
//! viscous damping (ligament, contact, bushing) is off — it vanishes in the quasi-static
//! limit — and friction has no stiction peak: μ rises to μ_d over v_s and stays there. The
//! falling branch of the stiction law (μ_s → μ_d between v_s and v_d) makes the equilibrium
//! non-unique under a prescribed path; with it Newton stalled at 0.3–0.8 N in 4 of the 12
//! thesis variations. The force difference is at most (μ_s − μ_d) F_n.
//!
//! Joints (holonomic constraints g(q) = 0, Jacobian G) enter as Lagrange rows: the
//! multipliers' reactions Gᵀλ are added to Q, and each step solves
//! `[−J + μS, −s Gᵀ; s G, 0] [δ; Δλ/s] = [Q + Gᵀλ; −s g]` (s the matrix's largest diagonal
//! entry), J including the reactions' own stiffness ∂(G(q)ᵀλ)/∂q by central differences of the
//! constraints alone; the merit adds ½ (s |g|)², and a solution must also hold the constraints
//! to 1e-9. A pendulum's only stiffness is its reaction's (tests/quasi_static.rs).
//!
//! Auxiliary states z (a controller's, [`crate::force::ForceElement::aux_count`]) are unknowns
//! whose rates r(q, z) must vanish: their steady state, and for a controller its ideal limit
//! ([`EvalOptions::ideal_control`], which this solver's evaluations set): z is its force and r
//! its error, so the sensor is held on the setpoint by whatever force that takes. They border
//! the step as the constraints do, `[.., −Q_z; .., ..; −s R_q, .., −s R_z] [..; Δz] = [..; s r]`,
//! their residual in the merit and held to the constraints' 1e-9.
//!
//! Damped Newton: solve `(−J + μ S) δ = Q` by LU (μ = 0 first, a Levenberg shift when the
//! step fails), cap the step at `max_step_m` / `max_step_rad` (caps that double after each
//! full capped step, up to 8×, and fall back after a cut one), and backtrack on the merit
//! `½ (|f|² + |τ/L|²)`; near the solution (residual below 0.03 N, 3e-3 N·m) a full step's
//! trial is evaluated without its Jacobian, evaluated again with it only if it does not
//! converge. Converged when every force component is below `tol_force_n` and every
//! torque below `tol_torque_nm`; or, when no descent is left, a step had to be cut 16-fold
//! and removed less than a quarter of the merit, or the merit stagnates (the
//! stiction band of friction, whose coefficient falls with slip speed, and the switching of
//! the deepest contact sample make the residual non-smooth), with a residual within
//! `accept_force_n` / `accept_torque_nm` (0.1 N, 0.02 N·m, i.e. within the friction force's
//! own size). The residual is reported with every result, and it is that of the loads the
//! result carries: when the solution is evaluated again for its outputs and answers otherwise
//! (the contacts' search state), Newton goes on from there. Otherwise it fails with an error
//! naming the scenario, the step and the residual.

use super::residual_norms;
use crate::error::{Error, Result};
use crate::mech::{BodyState, EvalOptions, Loads, System, Workspace};
use nalgebra::{DMatrix, DVector};

/// The step caps grow to at most this multiple of `max_step_m` / `max_step_rad` while full
/// capped steps are accepted (the first angle's pose moves millimetres from the assembly).
const MAX_REACH: f64 = 8.0;

/// A Newton step from a residual below these (N, N·m) is expected to converge: its trial is
/// evaluated without the Jacobian first.
const LAZY_FORCE_N: f64 = 0.03;
const LAZY_TORQUE_NM: f64 = 0.003;

/// Newton settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticOptions {
    /// Force tolerance (N).
    pub tol_force_n: f64,
    /// Torque tolerance (N·m).
    pub tol_torque_nm: f64,
    /// Maximum Newton iterations per step.
    pub max_iterations: usize,
    /// Step cap, translation (m).
    pub max_step_m: f64,
    /// Step cap, rotation (rad).
    pub max_step_rad: f64,
    /// Length scale turning torques into forces in the merit (m).
    pub length_scale_m: f64,
    /// Largest residual force accepted when Newton stagnates (N).
    pub accept_force_n: f64,
    /// Largest residual torque accepted when Newton stagnates (N·m).
    pub accept_torque_nm: f64,
    /// Whether viscous damping acts (with the path's velocities).
    pub viscous_damping: bool,
    /// Whether friction has its stiction peak (μ_s); off, μ_d.
    pub stiction: bool,
}

impl StaticOptions {
    /// The evaluation's switches, at time `t` (s).
    pub fn eval_options(&self, t: f64) -> EvalOptions {
        EvalOptions {
            damping: self.viscous_damping,
            stiction: self.stiction,
            t,
            ideal_control: true,
        }
    }
}

impl Default for StaticOptions {
    fn default() -> Self {
        StaticOptions {
            tol_force_n: 1e-3,
            tol_torque_nm: 1e-4,
            max_iterations: 60,
            max_step_m: 5e-4,
            max_step_rad: 0.02,
            length_scale_m: 0.05,
            accept_force_n: 0.1,
            accept_torque_nm: 0.02,
            viscous_damping: false,
            stiction: false,
        }
    }
}

/// A line search's direction: the Newton step, the merit where it starts, and whether its
/// trials are evaluated with their Jacobian (near the solution a full Newton step converges,
/// and its Jacobian, about a sixth of an evaluation, is wanted only if it does not).
struct Direction<'a> {
    delta: &'a DVector<f64>,
    /// The multipliers' change along the step (empty without constraints).
    dlambda: &'a DVector<f64>,
    /// The auxiliary unknowns' change along the step (empty without).
    dz: &'a DVector<f64>,
    phi: f64,
    jacobian: bool,
}

/// The previous converged state of a path and the time step to it, for velocity-dependent
/// forces.
pub struct Previous<'a> {
    /// Previous states.
    pub states: &'a [BodyState],
    /// Time between it and this step (s).
    pub dt: f64,
}

/// How a step converged.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StaticReport {
    /// Newton iterations.
    pub iterations: usize,
    /// System evaluations (with line-search trials).
    pub evaluations: usize,
    /// Largest residual force component (N).
    pub residual_force_n: f64,
    /// Largest residual torque component (N·m).
    pub residual_torque_nm: f64,
}

/// The quasi-static solver of one run: its buffers, reused across steps, and the run's
/// [`Workspace`] (the elements' warm starts), which it passes to every evaluation.
pub struct StaticSolver {
    workspace: Workspace,
    loads: Loads,
    /// The line search's trial loads, Jacobians included: an accepted trial becomes the next
    /// iterate without another evaluation.
    trial: Loads,
    /// Element outputs at the solution.
    pub outputs: Vec<f64>,
    /// Settings.
    pub options: StaticOptions,
    /// The time of the step being solved (s; [`EvalOptions::t`]).
    t: f64,
    /// The constraints' multipliers λ: their reactions Gᵀλ are added to the loads' Q, so the
    /// residual is that of the constrained equilibrium (kept from solve to solve as a warm
    /// start).
    lambda: DVector<f64>,
    /// The constraints' residual g and Jacobian G at the current state, and at the trial.
    g: DVector<f64>,
    gj: DMatrix<f64>,
    trial_g: DVector<f64>,
    trial_gj: DMatrix<f64>,
    /// The merit's weight of the constraint residual (N/m): the iteration matrix's largest
    /// diagonal entry at the last Newton step.
    g_weight: f64,
    /// The auxiliary unknowns z: each controller's force in its ideal limit (N), its residual
    /// the controller's error (m; [`EvalOptions::ideal_control`]), kept from solve to solve.
    pub aux: DVector<f64>,
}

/// A Newton step: the bodies' increments Δ, the multipliers' change Δλ, the auxiliary
/// unknowns' change Δz, and whether the step was capped.
type NewtonStep = (DVector<f64>, DVector<f64>, DVector<f64>, bool);

/// The constraints' residual below which they hold (m; dimensionless for directions).
const CONSTRAINT_TOL: f64 = 1e-9;

impl StaticSolver {
    /// A solver for `sys`.
    pub fn new(sys: &System, options: StaticOptions) -> StaticSolver {
        let m = sys.constraint_count();
        let naux = sys.naux();
        StaticSolver {
            workspace: Workspace::new(sys),
            loads: Loads::with_aux(sys.ndof, naux, true),
            trial: Loads::with_aux(sys.ndof, naux, true),
            outputs: vec![0.0; *sys.output_offsets.last().unwrap_or(&0)],
            options,
            t: 0.0,
            lambda: DVector::zeros(m),
            g: DVector::zeros(m),
            gj: DMatrix::zeros(m, sys.ndof),
            trial_g: DVector::zeros(m),
            trial_gj: DMatrix::zeros(m, sys.ndof),
            g_weight: 1.0,
            aux: DVector::zeros(naux),
        }
    }

    fn with_velocity(sys: &System, states: &mut [BodyState], prev: &Option<Previous>) {
        if let Some(p) = prev {
            let v = sys.difference(states, p.states) / p.dt;
            sys.set_velocities(states, &v);
        }
    }

    /// The merit of the current state: its residual's and, with constraints, their
    /// residual's weighted by `g_weight`.
    fn merit_now(&self, sys: &System) -> f64 {
        self.merit(sys, &self.loads.q)
            + self.constraint_merit(&self.g)
            + self.constraint_merit(&self.loads.aux_rate)
    }

    /// ½ (w |g|)², w the constraint weight (0 without constraints).
    fn constraint_merit(&self, g: &DVector<f64>) -> f64 {
        if g.is_empty() {
            0.0
        } else {
            0.5 * (self.g_weight * g.norm()).powi(2)
        }
    }

    /// Whether the constraints hold at the current state.
    fn constraints_hold(&self) -> bool {
        (self.g.is_empty() || self.g.amax() < CONSTRAINT_TOL)
            && (self.loads.aux_rate.is_empty() || self.loads.aux_rate.amax() < CONSTRAINT_TOL)
    }

    fn merit(&self, sys: &System, q: &DVector<f64>) -> f64 {
        let l = self.options.length_scale_m;
        let mut m = 0.0;
        for b in &sys.bodies {
            if let Some(o) = b.dof {
                for k in 0..3 {
                    m += q[o + k].powi(2) + (q[o + 3 + k] / l).powi(2);
                }
            }
        }
        0.5 * m
    }

    /// Solves for equilibrium in place at time `t` (s: what time-dependent elements read);
    /// `scenario` and `at` name the step in errors.
    pub fn solve(
        &mut self,
        sys: &System,
        states: &mut Vec<BodyState>,
        prev: Option<Previous>,
        t: f64,
        (scenario, at): (&str, &str),
    ) -> Result<StaticReport> {
        self.t = t;
        let o = self.options;
        let mut report = StaticReport::default();
        let inv_dt = prev.as_ref().map(|p| 1.0 / p.dt).unwrap_or(0.0);
        let mut mu = 0.0;
        self.begin(sys, states, &prev, (scenario, at), &mut report)?;
        // whether `outputs` belong to `states` (a rejected trial overwrites them)
        let mut fresh = true;
        let mut phi = self.merit_now(sys);
        let mut phi_window = phi;
        // the step caps' multiple: doubled after each full capped step, back to 1 on a cut
        let mut reach = 1.0;
        for it in 0..o.max_iterations {
            // stagnation: over 8 iterations the merit fell by less than 10% while the residual
            // is already within the acceptance bounds — accept (the residual is reported)
            if it > 0 && it % 8 == 0 {
                let (rf, rt) = residual_norms(sys, &self.loads.q);
                if phi > 0.9 * phi_window && rf < o.accept_force_n && rt < o.accept_torque_nm {
                    report.iterations = it;
                    match self.settle(
                        sys,
                        states,
                        fresh,
                        &mut report,
                        (o.accept_force_n, o.accept_torque_nm),
                    ) {
                        true => return Ok(report),
                        false => {
                            fresh = true;
                            phi = self.merit_now(sys);
                        }
                    }
                }
                phi_window = phi;
            }
            let (rf, rt) = residual_norms(sys, &self.loads.q);
            report.residual_force_n = rf;
            report.residual_torque_nm = rt;
            report.iterations = it;
            if rf < o.tol_force_n && rt < o.tol_torque_nm && self.constraints_hold() {
                if self.settle(
                    sys,
                    states,
                    fresh,
                    &mut report,
                    (o.tol_force_n, o.tol_torque_nm),
                ) {
                    return Ok(report);
                }
                fresh = true;
                phi = self.merit_now(sys);
                continue;
            }
            if !self.loads.want_jacobian {
                // the accepted trial was evaluated without its Jacobian, expected to converge:
                // evaluate it again, with it
                self.loads.want_jacobian = true;
                self.evaluate_loads(sys, states, &mut report);
                fresh = true;
                phi = self.merit_now(sys);
            }
            let Some((delta, dlambda, dz, capped)) =
                self.newton_step(sys, states, inv_dt, mu, reach)
            else {
                mu = if mu == 0.0 { 1e-8 } else { mu * 10.0 };
                continue;
            };
            if !self.g.is_empty() || !self.aux.is_empty() {
                // the constraint weight may have changed with the step's matrix
                phi = self.merit_now(sys);
            }
            let direction = Direction {
                delta: &delta,
                dlambda: &dlambda,
                dz: &dz,
                phi,
                jacobian: capped || rf > LAZY_FORCE_N || rt > LAZY_TORQUE_NM,
            };
            let (alpha, accepted) = self.line_search(sys, states, &prev, direction, &mut report);
            fresh = accepted;
            let settled = {
                let d = &delta * alpha;
                sys.bodies.iter().filter_map(|b| b.dof).all(|off| {
                    (0..3).all(|k| d[off + k].abs() < 1e-9)
                        && (0..3).all(|k| d[off + 3 + k].abs() < 1e-8)
                })
            };
            if !accepted {
                // no descent left: accept a residual within 100× the tolerances (reported with
                // the result), as at facet edges or in the stiction band of friction
                if (settled || mu >= 1e-2) && rf < o.accept_force_n && rt < o.accept_torque_nm {
                    report.iterations = it + 1;
                    if self.settle(
                        sys,
                        states,
                        false,
                        &mut report,
                        (o.accept_force_n, o.accept_torque_nm),
                    ) {
                        return Ok(report);
                    }
                    fresh = true;
                    phi = self.merit_now(sys);
                    continue;
                }
                mu = if mu == 0.0 { 1e-6 } else { mu * 10.0 };
                if mu > 1e6 {
                    break;
                }
                continue;
            }
            mu = (mu * 0.1).max(0.0);
            if mu < 1e-9 {
                mu = 0.0;
            }
            reach = if alpha < 1.0 {
                1.0
            } else if capped {
                (2.0 * reach).min(MAX_REACH)
            } else {
                reach
            };
            sys.check_finite(scenario, at, states, &self.outputs)?;
            let phi_new = self.merit_now(sys);
            // stalled: a step cut 16-fold or more that removed less than a quarter of the merit,
            // with the residual within the acceptance bounds — a kink of the contact forces
            // (the facets' edges) where Newton would crawl on; accept (the residual is reported)
            let stalled = alpha <= 1.0 / 16.0 && phi_new > 0.75 * phi;
            phi = phi_new;
            if stalled
                && self.settle(
                    sys,
                    states,
                    true,
                    &mut report,
                    (o.accept_force_n, o.accept_torque_nm),
                )
            {
                report.iterations = it + 1;
                return Ok(report);
            }
        }
        self.give_up(sys, states, fresh, report, (scenario, at))
    }

    /// `(states) => (the solver's loads and outputs)`, counted in `report`.
    fn evaluate_loads(&mut self, sys: &System, states: &[BodyState], report: &mut StaticReport) {
        sys.evaluate_with_aux(
            &mut self.workspace,
            states,
            self.aux.as_slice(),
            self.options.eval_options(self.t),
            &mut self.loads,
            &mut self.outputs,
        );
        report.evaluations += 1;
        if !self.g.is_empty() {
            sys.constraints_eval(states, &mut self.g, &mut self.gj);
            self.loads.q += self.gj.transpose() * &self.lambda;
        }
    }

    /// Starts a solve: refuses systems with auxiliary ODE states, sets the path's velocities
    /// and evaluates `states` with the Jacobian (and the constraints).
    fn begin(
        &mut self,
        sys: &System,
        states: &mut [BodyState],
        prev: &Option<Previous>,
        (scenario, at): (&str, &str),
        report: &mut StaticReport,
    ) -> Result<()> {
        Self::with_velocity(sys, states, prev);
        self.loads.want_jacobian = true;
        self.evaluate_loads(sys, states, report);
        sys.check_finite(scenario, at, states, &self.outputs)?;
        Ok(())
    }

    /// Ends a solve that ran out of iterations: accepted if the residual is within the
    /// acceptance bounds, else the error naming the scenario, the angle and the residual.
    fn give_up(
        &mut self,
        sys: &System,
        states: &[BodyState],
        fresh: bool,
        mut report: StaticReport,
        (scenario, at): (&str, &str),
    ) -> Result<StaticReport> {
        let o = self.options;
        let (rf, rt) = residual_norms(sys, &self.loads.q);
        if rf < o.accept_force_n
            && rt < o.accept_torque_nm
            && self.settle(
                sys,
                states,
                fresh,
                &mut report,
                (o.accept_force_n, o.accept_torque_nm),
            )
        {
            return Ok(report);
        }
        let (rf, rt) = residual_norms(sys, &self.loads.q);
        Err(Error::Convergence {
            scenario: scenario.into(),
            at: at.into(),
            residual: rf.max(rt / o.length_scale_m),
            iterations: report.iterations,
            detail: format!("largest force {rf:.3e} N, largest torque {rt:.3e} N·m"),
        })
    }

    /// The Newton step Δ solving (−(K + D/Δt) + μ S) Δ = Q, S the diagonal's largest entry (at
    /// least 1) — with constraints bordered by their rows (module doc), which also gives the
    /// multipliers' change Δλ (empty without) — capped per body to `reach` times the step
    /// caps; whether it was capped. `None` where the solve fails or is not finite.
    fn newton_step(
        &mut self,
        sys: &System,
        states: &[BodyState],
        inv_dt: f64,
        mu: f64,
        reach: f64,
    ) -> Option<NewtonStep> {
        let o = self.options;
        let n = sys.ndof;
        let m = self.g.len();
        let na = self.aux.len();
        // A = −(K + D/Δt) + μ S
        let mut a: DMatrix<f64> = -(&self.loads.k + &self.loads.d * inv_dt);
        if m > 0 {
            // the reactions' own stiffness ∂(G(q)ᵀλ)/∂q (their levers turn with the bodies),
            // by central differences of the constraints alone (cheap beside an evaluation)
            let h = 1e-7;
            let (mut gp, mut gjp) = (DVector::zeros(m), DMatrix::zeros(m, n));
            let (mut gm, mut gjm) = (DVector::zeros(m), DMatrix::zeros(m, n));
            for j in 0..n {
                let mut dx = DVector::zeros(n);
                dx[j] = h;
                sys.constraints_eval(&sys.moved(states, &dx), &mut gp, &mut gjp);
                sys.constraints_eval(&sys.moved(states, &(-dx)), &mut gm, &mut gjm);
                let col =
                    (gjp.transpose() * &self.lambda - gjm.transpose() * &self.lambda) / (2.0 * h);
                for i in 0..n {
                    a[(i, j)] -= col[i];
                }
            }
        }
        let diag_scale = (0..n).map(|i| a[(i, i)].abs()).fold(0.0, f64::max).max(1.0);
        if mu > 0.0 {
            for i in 0..n {
                a[(i, i)] += mu * diag_scale;
            }
        }
        let (mut delta, mut dlambda, mut dz) = if m == 0 && na == 0 {
            let step = a.lu().solve(&self.loads.q);
            (
                step.filter(|d| d.iter().all(|x| x.is_finite()))?,
                DVector::zeros(0),
                DVector::zeros(0),
            )
        } else {
            // [A, −s Gᵀ, −Q_z; s G, 0, 0; −s R_q, 0, −s R_z] [Δ; Δλ/s; Δz] = [Q; −s g; s r]:
            // the constraint rows and the controllers' residuals r (their errors, in their
            // ideal limit) scaled by the matrix's size
            self.g_weight = diag_scale;
            let s = diag_scale;
            let k = n + m + na;
            let mut big = DMatrix::zeros(k, k);
            big.view_mut((0, 0), (n, n)).copy_from(&a);
            let mut rhs = DVector::zeros(k);
            rhs.rows_mut(0, n).copy_from(&self.loads.q);
            if m > 0 {
                big.view_mut((0, n), (n, m))
                    .copy_from(&(-self.gj.transpose() * s));
                big.view_mut((n, 0), (m, n)).copy_from(&(&self.gj * s));
                rhs.rows_mut(n, m).copy_from(&(-&self.g * s));
            }
            if na > 0 {
                let (qz, rq, rz) = (&self.loads.q_z, &self.loads.aux_q, &self.loads.aux_z);
                big.view_mut((0, n + m), (n, na)).copy_from(&(-qz));
                big.view_mut((n + m, 0), (na, n)).copy_from(&(-rq * s));
                big.view_mut((n + m, n + m), (na, na)).copy_from(&(-rz * s));
                rhs.rows_mut(n + m, na)
                    .copy_from(&(&self.loads.aux_rate * s));
            }
            let sol = big
                .lu()
                .solve(&rhs)
                .filter(|d| d.iter().all(|x| x.is_finite()))?;
            (
                sol.rows(0, n).into_owned(),
                sol.rows(n, m) * s,
                sol.rows(n + m, na).into_owned(),
            )
        };
        // cap the step
        let mut scale: f64 = 1.0;
        for b in &sys.bodies {
            if let Some(off) = b.dof {
                let t = (0..3).map(|k| delta[off + k].powi(2)).sum::<f64>().sqrt();
                let r = (0..3)
                    .map(|k| delta[off + 3 + k].powi(2))
                    .sum::<f64>()
                    .sqrt();
                scale = scale
                    .min(reach * o.max_step_m / t.max(1e-300))
                    .min(reach * o.max_step_rad / r.max(1e-300));
            }
        }
        let capped = scale < 1.0;
        delta *= scale.min(1.0);
        dlambda *= scale.min(1.0);
        dz *= scale.min(1.0);
        Some((delta, dlambda, dz, capped))
    }

    /// Backtracking line search on the merit from `states` along `dir`: up to 12 halvings
    /// until the merit falls by the Armijo fraction; an accepted trial becomes `states` with
    /// its loads. Returns the step length and whether a trial was accepted.
    fn line_search(
        &mut self,
        sys: &System,
        states: &mut Vec<BodyState>,
        prev: &Option<Previous>,
        dir: Direction,
        report: &mut StaticReport,
    ) -> (f64, bool) {
        let o = self.options;
        let Direction {
            delta,
            dlambda,
            dz,
            phi,
            jacobian,
        } = dir;
        let mut alpha = 1.0;
        for _ in 0..12 {
            let mut trial = sys.moved(states, &(alpha * delta));
            Self::with_velocity(sys, &mut trial, prev);
            self.trial.want_jacobian = jacobian;
            let z_t = if dz.is_empty() {
                self.aux.clone()
            } else {
                &self.aux + dz * alpha
            };
            sys.evaluate_with_aux(
                &mut self.workspace,
                &trial,
                z_t.as_slice(),
                o.eval_options(self.t),
                &mut self.trial,
                &mut self.outputs,
            );
            report.evaluations += 1;
            let mut lambda_t = None;
            if !self.g.is_empty() {
                sys.constraints_eval(&trial, &mut self.trial_g, &mut self.trial_gj);
                let l = &self.lambda + dlambda * alpha;
                self.trial.q += self.trial_gj.transpose() * &l;
                lambda_t = Some(l);
            }
            let phi_t = self.merit(sys, &self.trial.q)
                + self.constraint_merit(&self.trial_g)
                + self.constraint_merit(&self.trial.aux_rate);
            if phi_t.is_finite() && phi_t <= phi * (1.0 - 1e-4 * alpha) {
                *states = trial;
                self.aux = z_t;
                std::mem::swap(&mut self.loads, &mut self.trial);
                if let Some(l) = lambda_t {
                    self.lambda = l;
                    std::mem::swap(&mut self.g, &mut self.trial_g);
                    std::mem::swap(&mut self.gj, &mut self.trial_gj);
                }
                return (alpha, true);
            }
            alpha *= 0.5;
        }
        (alpha, false)
    }

    /// Ends a solve at `states`: re-evaluates there unless `fresh` (a rejected trial left its
    /// outputs), and reports the residual of the loads the result carries. The contacts keep
    /// search state between evaluations (warm starts, in the run's workspace), so the same pose
    /// can evaluate to other forces after trials elsewhere (an interpolated depth with two
    /// nearby maxima answers the one its warm start tracks). Returns false, and leaves the fresh loads
    /// for Newton to go on from, when that residual is not within `bounds` (N, N·m).
    fn settle(
        &mut self,
        sys: &System,
        states: &[BodyState],
        fresh: bool,
        report: &mut StaticReport,
        bounds: (f64, f64),
    ) -> bool {
        if !fresh {
            self.evaluate_loads(sys, states, report);
        }
        let (rf, rt) = residual_norms(sys, &self.loads.q);
        report.residual_force_n = rf;
        report.residual_torque_nm = rt;
        rf < bounds.0 && rt < bounds.1 && self.constraints_hold()
    }

    /// Has `helper` evaluate every second mesh contact of `sys` ([`crate::mech::split`]);
    /// `None` takes them back. The numbers are the same either way.
    pub fn set_helper(&mut self, sys: &System, helper: Option<crate::mech::split::Helper>) {
        self.workspace.set_helper(sys, helper);
    }

    /// The run's workspace, handed on (e.g. to the integrator a static solve starts).
    pub fn into_workspace(self) -> Workspace {
        self.workspace
    }

    /// Generalised forces at the last solution.
    pub fn residual(&self) -> &DVector<f64> {
        &self.loads.q
    }
}
