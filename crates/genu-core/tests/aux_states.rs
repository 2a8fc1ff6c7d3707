//! Auxiliary ODE states solved inside the BDF2 Newton with the mechanics
//! (`ForceElement::aux_count`): a PID controller holding a hanging mass at a height, its
//! integral I one such state (İ = e), against a classical fourth-order Runge–Kutta
//! integration of the same three equations; and the quasi-static solver's steady state.

mod common;
use common::{free, ground};
use genu_core::control::pid::{Pid, PidGains};
use genu_core::force::gravity::Gravity;
use genu_core::force::{Category, EvalContext, ForceElement};
use genu_core::math::Vec3;
use genu_core::mech::{BodyId, BodyState, Loads, Pose, Scratch, System};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};
use genu_core::solve::quasi_static::{StaticOptions, StaticSolver};

/// A vertical PID force on body 1's centre of mass holding its height at `target` (m): the
/// error e = target − y, its rate −v_y, the integral I its one auxiliary state (İ = e while
/// the output is not clamped). Outputs: the force (N) and I (m·s).
struct Hold {
    pid: Pid,
    target: f64,
}

impl ForceElement for Hold {
    fn name(&self) -> &str {
        "hold"
    }
    fn category(&self) -> Category {
        Category::Muscle
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["force_N", "integral_m_s"]
    }
    fn aux_count(&self) -> usize {
        1
    }
    fn aux_atol(&self) -> f64 {
        1e-9
    }
    fn eval(&self, ctx: &EvalContext, _: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        let dof = ctx.bodies[BodyId(1)].dof.unwrap();
        let s = &ctx.states[1];
        let integral = ctx.aux.first().copied().unwrap_or(0.0);
        let (e, e_rate) = (self.target - s.world_from_body.p.y, -s.v.y);
        let o = self.pid.output(e, e_rate, integral);
        loads.q[dof + 1] += o.force_n;
        let (z, jac) = (ctx.aux_base, loads.want_jacobian);
        if loads.has_aux(z + 1, jac) {
            loads.aux_rate[z] = self.pid.integral_rate(e, &o);
            if jac {
                let (de, de_rate, di) = self.pid.derivatives(&o);
                // ∂f/∂y = −∂f/∂e, ∂f/∂v_y = −∂f/∂ė; İ = e: ∂İ/∂y = −1 (unclamped)
                loads.k[(dof + 1, dof + 1)] -= de;
                loads.d[(dof + 1, dof + 1)] -= de_rate;
                loads.q_z[(dof + 1, z)] += di;
                if !o.clamped {
                    loads.aux_q[(z, dof + 1)] -= 1.0;
                }
            }
        }
        out[0] = o.force_n;
        out[1] = integral;
    }
}

/// A 2 kg mass under gravity, released at rest 0.1 m below its target and held there by a PID
/// (K_p 1 N/mm, K_i 1 N/(mm·s), K_d 0.1 N·s/mm; gains on millimetres as model files give
/// them) with the output range of a 500 mm² muscle, 5–500 N, which the run stays inside
/// (100 N at the most): the integral rises to take up the weight, I → m g / K_i.
fn system() -> (System, Pid, f64, f64) {
    let pid = Pid::new(
        PidGains {
            kp_n_per_mm: 1.0,
            ki_n_per_mm_s: 1.0,
            kd_n_s_per_mm: 0.1,
        },
        500.0,
    )
    .unwrap();
    let (m, g) = (2.0, 9.81);
    let sys = System::new(
        vec![ground(), free("mass", m, 1e-3)],
        vec![
            Box::new(Gravity {
                g: Vec3::new(0.0, -g, 0.0),
            }),
            Box::new(Hold { pid, target: 0.1 }),
        ],
        vec![],
    );
    (sys, pid, m, g)
}

/// The same three equations (y, v, I) by RK4 at `dt`, the force clamped as the element does.
fn rk4(pid: &Pid, m: f64, g: f64, target: f64, t_end: f64, dt: f64) -> (f64, f64) {
    let rate = |x: [f64; 3]| {
        let (y, v, i) = (x[0], x[1], x[2]);
        let o = pid.output(target - y, -v, i);
        [v, o.force_n / m - g, pid.integral_rate(target - y, &o)]
    };
    // starting where the force balances gravity's floor: at rest, y = 0, I = 0
    let mut x = [0.0, 0.0, 0.0];
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        let k1 = rate(x);
        let add =
            |a: [f64; 3], b: [f64; 3], c: f64| [a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2]];
        let k2 = rate(add(x, k1, dt / 2.0));
        let k3 = rate(add(x, k2, dt / 2.0));
        let k4 = rate(add(x, k3, dt));
        for j in 0..3 {
            x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
    }
    (x[0], x[2])
}

#[test]
fn a_pid_integral_solved_with_the_mechanics_matches_runge_kutta() {
    let (sys, pid, m, g) = system();
    assert_eq!(sys.naux(), 1);
    let start = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose::identity()),
    ];
    let opts = DynamicOptions {
        atol_m: 1e-9,
        atol_rad: 1e-9,
        h_max: 2e-3,
        ..Default::default()
    };
    let mut it = Integrator::new(&sys, 0.0, start, opts);
    let mut moved = 0.0f64;
    for t in [0.25, 0.5, 1.0, 2.0, 4.0] {
        it.advance_to(&sys, t, "hold").unwrap();
        let (y, i) = (it.states[1].world_from_body.p.y, it.aux[0]);
        let (y_ref, i_ref) = rk4(&pid, m, g, 0.1, t, 1e-5);
        moved = moved.max(y.abs());
        assert!(
            (y - y_ref).abs() < 1e-6,
            "at {t} s: y = {y} m, Runge–Kutta {y_ref} m"
        );
        assert!(
            (i - i_ref).abs() < 1e-6,
            "at {t} s: I = {i} m·s, Runge–Kutta {i_ref} m·s"
        );
        assert_eq!(it.outputs[1], i, "the element reads the integrator's state");
    }
    // it rose to the target, and the integral took up the weight (19.6 N): within 0.5 N and
    // 1 mm at 4 s (19.5 N and 0.12 mm off by Runge–Kutta)
    assert!(moved > 0.09, "moved {moved} m");
    let (y, i) = (it.states[1].world_from_body.p.y, it.aux[0]);
    assert!((y - 0.1).abs() < 1e-3, "y = {y} m at 4 s");
    assert!((i * pid.ki - m * g).abs() < 0.5, "K_i I = {} N", i * pid.ki);
    assert!(
        it.outputs[0] < 100.0 + 1e-9,
        "the force stays in range: {} N",
        it.outputs[0]
    );
}

/// The quasi-static solver takes auxiliary states as unknowns whose rates vanish (the ODE's
/// steady state): the held mass sits at its target (İ = e = 0, to 1e-9 m) with the integral
/// carrying its weight, I = m g / K_i (to the solver's 1e-3 N over K_i).
#[test]
fn the_quasi_static_solver_finds_the_auxiliary_states_steady_state() {
    let (sys, pid, m, g) = system();
    let mut states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose::identity()),
    ];
    let mut solver = StaticSolver::new(&sys, StaticOptions::default());
    solver
        .solve(&sys, &mut states, None, 0.0, ("hold", "t = 0 s"))
        .unwrap();
    let target = 0.1;
    assert!((states[1].world_from_body.p.y - target).abs() < 1e-9);
    let ki = pid.ki; // N/(m·s)
    assert!(
        (solver.aux[0] - m * g / ki).abs() < 1e-3 / ki,
        "I = {}",
        solver.aux[0]
    );
}
