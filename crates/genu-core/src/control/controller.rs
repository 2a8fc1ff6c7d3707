//! A position controller (thesis §2.4): a sensor — the height of a body point along a world
//! axis (the femoral head's, the hip's) —, a setpoint trajectory and the PID law
//! ([`super::pid`]); one evaluation gives what the muscles it drives need: the error, the
//! force and whether it is clamped, the integral's rate, and their derivatives with respect to
//! the sensor body's increments (δp, δθ), its velocities (v, ω) and the integral state.
//!
//! With the sensor point x = p + r (r = R r_local) and the unit axis a,
//!
//! ```text
//!     h = a · x,                 ∂h/∂(δp, δθ) = (a, r × a)
//!     ḣ = a · (v + ω × r),       ∂ḣ/∂(v, ω)  = (a, r × a)
//!                                ∂ḣ/∂(δp, δθ) = (0, (ω·r) a − (a·r) ω)
//!     e = q_d(t) − h,  ė = q̇_d(t) − ḣ,   f = PID(e, ė, I),   İ = e (0 while clamped)
//! ```

use super::pid::{Pid, PidOutput};
use super::trajectory::Quintic;
use crate::force::{Attachment, EvalContext};
use crate::math::Vec3;

/// Six derivatives over one body's increments or velocities (linear, then angular).
pub type Row6 = [f64; 6];

/// The height of a body point along a world axis.
#[derive(Debug, Clone, Copy)]
pub struct Sensor {
    /// The point.
    pub point: Attachment,
    /// The axis (world, unit): up.
    pub axis: Vec3,
}

/// A controller: sensor, setpoint and law.
#[derive(Debug, Clone, Copy)]
pub struct Controller {
    /// What it measures.
    pub sensor: Sensor,
    /// Where it should be (m, over time).
    pub setpoint: Quintic,
    /// The law and its output range.
    pub pid: Pid,
}

/// One evaluation of a [`Controller`].
#[derive(Debug, Clone, Copy)]
pub struct ControlOutput {
    /// The error q_d − h (m) and its rate (m/s).
    pub error_m: f64,
    /// The error's rate (m/s).
    pub error_rate_m_s: f64,
    /// The law's output.
    pub pid: PidOutput,
    /// İ (m): the error, or 0 while clamped.
    pub integral_rate: f64,
    /// The sensor body's degree-of-freedom offset (None: fixed or prescribed — no
    /// derivatives with respect to it).
    pub dof: Option<usize>,
    /// ∂f/∂(δp, δθ) (N/m, N/rad).
    pub df_dq: Row6,
    /// ∂f/∂(v, ω) (N·s/m, N·s/rad).
    pub df_dv: Row6,
    /// ∂f/∂I (N/(m·s)).
    pub df_di: f64,
    /// ∂İ/∂(δp, δθ) (∂İ/∂(v, ω) and ∂İ/∂I are zero).
    pub dr_dq: Row6,
}

fn row(a: &Vec3, b: &Vec3) -> Row6 {
    [a.x, a.y, a.z, b.x, b.y, b.z]
}

impl Controller {
    /// The controller at the state of `ctx` (its time for the setpoint), with the integral
    /// state `integral` (m·s).
    pub fn evaluate(&self, ctx: &EvalContext, integral: f64) -> ControlOutput {
        let a = self.sensor.axis;
        let (x, r, dof, vel) = ctx.point(&self.sensor.point);
        let w = ctx.states[self.sensor.point.body].w;
        let (h, hdot) = (a.dot(&x), a.dot(&vel));
        let (qd, qd_rate, _) = self.setpoint.at(ctx.t);
        let (e, e_rate) = (qd - h, qd_rate - hdot);
        let pid = self.pid.output(e, e_rate, integral);
        let (de, de_rate, di) = self.pid.derivatives(&pid);
        let rxa = r.cross(&a);
        let dh_dq = row(&a, &rxa);
        let dhdot_dv = dh_dq;
        let dhdot_dq = row(&Vec3::zeros(), &(w.dot(&r) * a - a.dot(&r) * w));
        let mut out = ControlOutput {
            error_m: e,
            error_rate_m_s: e_rate,
            pid,
            integral_rate: self.pid.integral_rate(e, &pid),
            dof,
            df_dq: [0.0; 6],
            df_dv: [0.0; 6],
            df_di: di,
            dr_dq: [0.0; 6],
        };
        for k in 0..6 {
            out.df_dq[k] = -de * dh_dq[k] - de_rate * dhdot_dq[k];
            out.df_dv[k] = -de_rate * dhdot_dv[k];
            if !pid.clamped {
                out.dr_dq[k] = -dh_dq[k];
            }
        }
        out
    }
}

impl Controller {
    /// The controller's ideal limit (the quasi-static solver's): its force `force` (N) is an
    /// unknown the solver finds with the sensor held to the setpoint — `integral_rate` is the
    /// residual e = q_d − h (m) that must vanish, with ∂e/∂(δp, δθ) = −(a, r × a) as `dr_dq`
    /// and ∂f/∂z = 1 as `df_di`; `clamped` says whether the force lies outside the law's
    /// range (it is not clamped).
    pub fn evaluate_ideal(&self, ctx: &EvalContext, force: f64) -> ControlOutput {
        let a = self.sensor.axis;
        let (x, r, dof, vel) = ctx.point(&self.sensor.point);
        let (qd, qd_rate, _) = self.setpoint.at(ctx.t);
        let e = qd - a.dot(&x);
        let dh_dq = row(&a, &r.cross(&a));
        ControlOutput {
            error_m: e,
            error_rate_m_s: qd_rate - a.dot(&vel),
            pid: PidOutput {
                force_n: force,
                unclamped_n: force,
                clamped: !(self.pid.f_min_n..=self.pid.f_max_n).contains(&force),
            },
            integral_rate: e,
            dof,
            df_dq: [0.0; 6],
            df_dv: [0.0; 6],
            df_di: 1.0,
            dr_dq: dh_dq.map(|v| -v),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::pid::PidGains;
    use crate::math::{exp_so3, Mat3};
    use crate::mech::{Body, BodyId, BodyState, EvalOptions, Motion, Pose, System};
    use nalgebra::DVector;

    fn system() -> System {
        let body = |name: &str, motion| Body {
            name: name.into(),
            mass_kg: 1.0,
            inertia_kg_m2: Mat3::identity() * 1e-3,
            motion,
            dof: None,
        };
        System::new(
            vec![body("ground", Motion::Fixed), body("pelvis", Motion::Free)],
            vec![],
            vec![],
        )
    }

    fn controller(kp: f64) -> Controller {
        Controller {
            sensor: Sensor {
                point: Attachment {
                    body: BodyId(1),
                    local: Vec3::new(0.03, -0.02, 0.05),
                },
                axis: Vec3::new(0.1, 1.0, -0.2).normalize(),
            },
            setpoint: Quintic {
                from: 0.9,
                to: 0.6,
                t0: 0.5,
                t1: 2.7,
            },
            pid: Pid::new(
                PidGains {
                    kp_n_per_mm: kp,
                    ki_n_per_mm_s: 5.0,
                    kd_n_s_per_mm: 3.0,
                },
                2147.0,
            )
            .unwrap(),
        }
    }

    /// The derivatives against central differences of the force and the integral's rate,
    /// along each increment, velocity and the integral, at a turned, moving, mid-descent state
    /// inside the output range; and all zero (the rate too) while the output is clamped.
    #[test]
    fn the_derivatives_match_central_differences_and_vanish_when_clamped() {
        let sys = system();
        let c = controller(3.0);
        let state = BodyState {
            world_from_body: Pose {
                r: exp_so3(&Vec3::new(0.3, -0.2, 0.4)),
                p: Vec3::new(0.01, 0.70, -0.02),
            },
            v: Vec3::new(0.05, -0.3, 0.02),
            w: Vec3::new(0.4, -0.7, 0.9),
        };
        let states = vec![BodyState::at_rest(Pose::identity()), state];
        let opts = EvalOptions::DYNAMIC.at(1.4);
        let at = |s: &[BodyState], i: f64| {
            let ctx = crate::force::EvalContext::new(&sys.bodies, s, opts);
            c.evaluate(&ctx, i)
        };
        let o = at(&states, 0.01);
        assert!(!o.pid.clamped, "{:?}", o.pid);
        assert_eq!(o.dof, Some(0));
        let h = 1e-7;
        for k in 0..6 {
            let mut dx = DVector::zeros(6);
            dx[k] = h;
            let (p, m) = (
                at(&sys.moved(&states, &dx), 0.01),
                at(&sys.moved(&states, &(-dx)), 0.01),
            );
            let fd = (p.pid.force_n - m.pid.force_n) / (2.0 * h);
            assert!(
                (fd - o.df_dq[k]).abs() < 1e-5 * o.df_dq[k].abs().max(1.0),
                "∂f/∂q[{k}]: {fd} against {}",
                o.df_dq[k]
            );
            let fd = (p.integral_rate - m.integral_rate) / (2.0 * h);
            assert!(
                (fd - o.dr_dq[k]).abs() < 1e-6,
                "∂İ/∂q[{k}]: {fd} against {}",
                o.dr_dq[k]
            );
            let mut v = sys.velocities(&states);
            v[k] += h;
            let mut sp = states.clone();
            sys.set_velocities(&mut sp, &v);
            v[k] -= 2.0 * h;
            let mut sm = states.clone();
            sys.set_velocities(&mut sm, &v);
            let fd = (at(&sp, 0.01).pid.force_n - at(&sm, 0.01).pid.force_n) / (2.0 * h);
            assert!(
                (fd - o.df_dv[k]).abs() < 1e-5 * o.df_dv[k].abs().max(1.0),
                "∂f/∂v[{k}]: {fd} against {}",
                o.df_dv[k]
            );
        }
        let fd =
            (at(&states, 0.01 + h).pid.force_n - at(&states, 0.01 - h).pid.force_n) / (2.0 * h);
        assert!(
            (fd - o.df_di).abs() < 1e-5 * o.df_di,
            "∂f/∂I: {fd} against {}",
            o.df_di
        );
        // the setpoint is read at the context's time: mid-descent here, 0.9 m before
        let early = crate::force::EvalContext::new(&sys.bodies, &states, EvalOptions::DYNAMIC);
        let h_now = c.sensor.axis.dot(&early.point(&c.sensor.point).0);
        assert!((c.evaluate(&early, 0.0).error_m - (0.9 - h_now)).abs() < 1e-12);
        // a stiff gain asks for more than F_max: clamped, no derivative, no integration
        let stiff = controller(3000.0);
        let ctx = crate::force::EvalContext::new(&sys.bodies, &states, opts);
        let o = stiff.evaluate(&ctx, 0.0);
        assert!(o.pid.clamped, "{:?}", o.pid);
        assert_eq!((o.integral_rate, o.df_di), (0.0, 0.0));
        assert!(o
            .df_dq
            .iter()
            .chain(&o.df_dv)
            .chain(&o.dr_dq)
            .all(|d| *d == 0.0));
    }
}
