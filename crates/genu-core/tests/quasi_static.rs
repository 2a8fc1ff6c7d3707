//! The quasi-static solver on a problem with a known answer: a body hanging from a ligament
//! bundle under gravity comes to rest where the bundle force equals its weight
//! (cf. opensim-core's testForces: ligament force = block weight), and the strain is the
//! Blankevoort curve's inverse at that force. A load the model cannot carry fails with an
//! error naming the step and the residual, never a silent answer. Joints enter as Lagrange
//! rows: a pendulum rests along gravity, a sprung block on an incline where the spring holds it.

mod common;
use common::{free, ground};
use genu_core::force::gravity::Gravity;
use genu_core::force::ligament::Ligament;
use genu_core::force::Attachment;
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::BodyId;
use genu_core::mech::{BodyState, Pose, System};
use genu_core::solve::quasi_static::{StaticOptions, StaticSolver};

fn hanging(mass: f64, k: f64) -> (System, Vec<BodyState>) {
    let lig = |name: &str, x: f64| Ligament {
        name: name.into(),
        k,
        l0: 0.1,
        eps_l: 0.03,
        damping: 0.0,
        eps_damp: 0.01,
        path: vec![
            Attachment {
                body: BodyId(0),
                local: Vec3::new(x, 0.0, 0.0),
            },
            Attachment {
                body: BodyId(1),
                local: Vec3::new(x, 0.0, 0.0),
            },
        ],
        wrap: None,
    };
    // two parallel bundles 2 cm apart keep the block from swinging about the vertical line
    let forces: Vec<Box<dyn genu_core::force::ForceElement>> = vec![
        Box::new(lig("left", -0.01)),
        Box::new(lig("right", 0.01)),
        Box::new(Gravity {
            g: Vec3::new(0.0, -9.81, 0.0),
        }),
    ];
    let sys = System::new(vec![ground(), free("block", mass, 1e-3)], forces, vec![]);
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose {
            r: Mat3::identity(),
            p: Vec3::new(0.0, -0.1, 0.0),
        }),
    ];
    (sys, states)
}

#[test]
fn hanging_block_ligament_force_equals_weight() {
    let (sys, mut states) = hanging(2.0, 2000.0);
    let mut solver = StaticSolver::new(&sys, StaticOptions::default());
    let report = solver
        .solve(&sys, &mut states, None, 0.0, ("hanging", "load 1"))
        .unwrap();
    let weight = 2.0 * 9.81;
    let (f_left, f_right) = (solver.outputs[0], solver.outputs[3]);
    assert!(
        (f_left + f_right - weight).abs() < 2e-3,
        "{f_left} + {f_right} N vs {weight} N"
    );
    assert!((f_left - f_right).abs() < 1e-3);
    // each bundle carries 9.81 N = k ε²/(4 ε_L) (toe region) → ε = √(4 ε_L F / k)
    let eps = (4.0 * 0.03 * weight / 2.0 / 2000.0f64).sqrt();
    assert!(
        (solver.outputs[1] - eps).abs() < 1e-6,
        "strain {} vs {eps}",
        solver.outputs[1]
    );
    assert!(
        report.residual_force_n < 1e-3 && report.iterations < 40,
        "{report:?}"
    );
}

#[test]
fn impossible_equilibrium_fails_with_a_clear_error() {
    // a 1 kg block on bundles of 1e-6 N per unit strain would stretch them ≈ 10⁵ times
    let (sys, mut states) = hanging(1.0, 1e-6);
    let mut solver = StaticSolver::new(
        &sys,
        StaticOptions {
            max_iterations: 20,
            ..Default::default()
        },
    );
    let err = solver
        .solve(&sys, &mut states, None, 0.0, ("hanging", "driver 42.0°"))
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("hanging: did not converge at driver 42.0°: residual"),
        "{err}"
    );
    assert!(err.contains("largest force"), "{err}");
}

#[test]
fn non_finite_forces_are_caught_and_named() {
    // a bundle of zero zero-load length has infinite strain: its force is not finite
    let (mut sys, mut states) = hanging(1.0, 2000.0);
    sys.forces[0].set_zero_load_length(0.0);
    let mut solver = StaticSolver::new(&sys, StaticOptions::default());
    let err = solver
        .solve(&sys, &mut states, None, 0.0, ("hanging", "driver 5.0°"))
        .unwrap_err()
        .to_string();
    assert_eq!(
        err,
        "hanging: non-finite state at driver 5.0°: element 'left' (output force_N)"
    );
    // and the dynamic solver names the body whose forces are not finite
    let mut it = genu_core::solve::dynamic::Integrator::new(&sys, 0.0, states, Default::default());
    let err = it
        .advance_to(&sys, 0.01, "hanging")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("hanging: non-finite state at t = 0.000000 s: body 'block'"),
        "{err}"
    );
}

/// A pendulum on a revolute joint (a bob of 1.5 kg, its centre 0.3 m below the hinge) under
/// gravity tilted by atan(0.4) comes to rest along it: the quasi-static solver carries the
/// joint's equations as Lagrange rows, its only stiffness the reaction's (m g l).
#[test]
fn a_pendulum_on_a_joint_rests_along_gravity() {
    let (m, l, g) = (1.5, 0.3, 9.81);
    let gravity = Vec3::new(0.4 * g, -g, 0.0);
    let (sys, mut states) = common::pendulum(m, l, 1e-3, gravity, 0.0);
    let mut solver = StaticSolver::new(&sys, StaticOptions::default());
    let report = solver
        .solve(&sys, &mut states, None, 0.0, ("pendulum", "rest"))
        .unwrap();
    let p = states[1].world_from_body.p;
    let along = gravity.normalize() * l;
    assert!(
        (p - along).norm() < 1e-9,
        "bob at {p:?}, along gravity {along:?} ({} iterations)",
        report.iterations
    );
    assert!(report.residual_force_n < 1e-3, "{report:?}");
}

/// A block on a frictionless 30° incline (a prismatic joint along it) held by a spring along
/// the incline of 400 N/m: it rests where the spring carries gravity's component along the
/// incline, x = m g sin α / k, and the joint's multipliers carry the rest of its weight.
#[test]
fn a_block_on_an_incline_rests_where_its_spring_holds_it() {
    use genu_core::force::bushing::Bushing;
    use genu_core::mech::joint::{perpendiculars, Prismatic};
    let (m, g, k, alpha) = (2.0, 9.81, 400.0, 30f64.to_radians());
    let along = Vec3::new(alpha.cos(), -alpha.sin(), 0.0);
    let [p1, p2] = perpendiculars(&along);
    let origin = Attachment {
        body: BodyId(0),
        local: Vec3::zeros(),
    };
    let slider = Prismatic {
        name: "incline".into(),
        on_parent: origin,
        on_child: Attachment {
            body: BodyId(1),
            local: Vec3::zeros(),
        },
        triad_parent: [along, p1, p2],
        triad_child: [along, p1, p2],
    };
    // the spring's frame has x along the incline; stiff across it does not matter (the joint)
    let axes = Mat3::from_columns(&[along, p1, p2]);
    let spring = Bushing {
        name: "spring".into(),
        frame1: Attachment {
            body: BodyId(1),
            local: Vec3::zeros(),
        },
        axes1: axes,
        frame2: origin,
        axes2: axes,
        k_t: Vec3::new(k, 0.0, 0.0),
        k_r: Vec3::zeros(),
        c_t: Vec3::zeros(),
        c_r: Vec3::zeros(),
    };
    let sys = System::new(
        vec![ground(), free("block", m, 1e-3)],
        vec![
            Box::new(Gravity {
                g: Vec3::new(0.0, -g, 0.0),
            }),
            Box::new(spring),
        ],
        vec![Box::new(slider)],
    );
    let mut states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose::identity()),
    ];
    StaticSolver::new(&sys, StaticOptions::default())
        .solve(&sys, &mut states, None, 0.0, ("incline", "rest"))
        .unwrap();
    let x = states[1].world_from_body.p;
    let expected = along * (m * g * alpha.sin() / k);
    assert!(
        (x - expected).norm() < 1e-9,
        "at {x:?}, expected {expected:?}"
    );
}
