//! The evaluation's time reaches the force elements (`EvalContext::t`): a force that grows
//! linearly with time, F = k t x̂, moves a free mass as the integral says, x = k t³ / 6m, under
//! the dynamic solver, and holds a spring at x = k t / k_s at each step of the quasi-static
//! solver — with the same force read at time zero, neither would move.

mod common;
use common::{free, ground};
use genu_core::force::bushing::Bushing;
use genu_core::force::{Attachment, Category, EvalContext, ForceElement};
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::{BodyId, BodyState, Loads, Pose, Scratch, System};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};
use genu_core::solve::quasi_static::{StaticOptions, StaticSolver};

/// F = k t along x at the centre of mass of body 1 (N; k in N/s); its output is t.
struct Ramp {
    k: f64,
}

impl ForceElement for Ramp {
    fn name(&self) -> &str {
        "ramp"
    }
    fn category(&self) -> Category {
        Category::Bushing
    }
    fn outputs(&self) -> Vec<&'static str> {
        vec!["t_s"]
    }
    fn eval(&self, ctx: &EvalContext, _: &mut Scratch, loads: &mut Loads, out: &mut [f64]) {
        let dof = ctx.bodies[BodyId(1)].dof;
        loads.force_q(dof, &Vec3::zeros(), &Vec3::new(self.k * ctx.t, 0.0, 0.0));
        out[0] = ctx.t;
    }
}

/// A free mass of `m` kg pushed by the ramp, and held by a spring of `ks` N/m to the ground
/// (along x, and stiff in every other direction so the quasi-static problem is not singular).
fn system(m: f64, k: f64, ks: f64) -> System {
    let spring = Bushing {
        name: "spring".into(),
        frame1: Attachment {
            body: BodyId(1),
            local: Vec3::zeros(),
        },
        axes1: Mat3::identity(),
        frame2: Attachment {
            body: BodyId(0),
            local: Vec3::zeros(),
        },
        axes2: Mat3::identity(),
        k_t: Vec3::new(ks, 1e4, 1e4),
        k_r: Vec3::repeat(10.0),
        c_t: Vec3::zeros(),
        c_r: Vec3::zeros(),
    };
    System::new(
        vec![ground(), free("mass", m, 1e-3)],
        vec![Box::new(Ramp { k }), Box::new(spring)],
        vec![],
    )
}

#[test]
fn a_force_that_grows_with_time_moves_a_mass_as_its_integral_says() {
    let (m, k) = (2.0, 3.0);
    let sys = system(m, k, 0.0);
    let start = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose::identity()),
    ];
    let opts = DynamicOptions {
        atol_m: 1e-10,
        atol_rad: 1e-10,
        h_max: 1e-2,
        ..Default::default()
    };
    let mut it = Integrator::new(&sys, 0.0, start, opts);
    for t in [0.5, 1.0, 2.0] {
        it.advance_to(&sys, t, "ramp").unwrap();
        let x = it.states[1].world_from_body.p.x;
        let exact = k * t * t * t / (6.0 * m);
        // BDF2 at this tolerance: within 1e-5 of it (2.2e-6 measured at 0.5 s); a force read
        // at the step's start instead of its end would miss by ≈ 3h/2t, 3e-3 for 1 ms steps
        assert!(
            (x - exact).abs() < 1e-5 * exact,
            "at {t} s: x = {x} m, the integral {exact} m"
        );
        // the element saw the step's own time
        let mut loads = Loads::new(sys.ndof, false);
        let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
        it.evaluate_current(&sys, &mut loads, &mut out);
        assert_eq!(out[0], t);
    }
}

#[test]
fn the_quasi_static_solver_evaluates_at_the_step_s_time() {
    let (k, ks) = (3.0, 500.0);
    let sys = system(1.0, k, ks);
    let mut solver = StaticSolver::new(&sys, StaticOptions::default());
    for t in [0.0, 1.0, 2.5] {
        let mut states = vec![
            BodyState::at_rest(Pose::identity()),
            BodyState::at_rest(Pose::identity()),
        ];
        solver
            .solve(&sys, &mut states, None, t, ("ramp", &format!("t = {t} s")))
            .unwrap();
        let x = states[1].world_from_body.p.x;
        assert!(
            (x - k * t / ks).abs() < 1e-9,
            "at {t} s: x = {x} m, k t / k_s = {} m",
            k * t / ks
        );
        assert_eq!(solver.outputs[0], t);
    }
}
