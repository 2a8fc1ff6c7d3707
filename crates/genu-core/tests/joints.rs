//! The joint primitives (mech/joint): each constraint's Jacobian against central differences
//! of its residuals, away from the assembly (so every term, the offset's included, counts),
//! and each joint in motion against what mechanics says: a slider on a frictionless incline
//! accelerates at g sin α and never turns; a body held in a plane falls in it at g whatever
//! pushes it out, spinning freely about the normal; a ball-and-socket pendulum keeps its
//! energy and its angular momentum about the vertical through the pivot (gravity has no
//! moment about that line), and swings with the compound pendulum's period.

mod common;
use common::{compound_pendulum_period, free, ground, Crossings};
use genu_core::force::gravity::Gravity;
use genu_core::force::Attachment;
use genu_core::math::{exp_so3, log_so3, Vec3};
use genu_core::mech::joint::{
    perpendiculars, Constraint, Planar, PointOnLine, Prismatic, Revolute, Spherical,
};
use genu_core::mech::BodyId;
use genu_core::mech::{BodyState, Pose, System};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};
use nalgebra::{DMatrix, DVector};

/// Every kind of joint between two free bodies, from points and axes given in world
/// coordinates at the identity assembly (both bodies' frames at the origin, as built here).
fn joints(parent: usize, child: usize, origin: Vec3, axis: Vec3) -> Vec<Box<dyn Constraint>> {
    let axis = axis.normalize();
    let [p1, p2] = perpendiculars(&axis);
    let (on_parent, on_child) = (
        Attachment {
            body: BodyId(parent),
            local: origin,
        },
        Attachment {
            body: BodyId(child),
            local: origin,
        },
    );
    vec![
        Box::new(Spherical {
            name: "ball".into(),
            on_parent,
            on_child,
        }),
        Box::new(Revolute {
            name: "hinge".into(),
            on_parent,
            on_child,
            axis_parent: axis,
            perp_child: [p1, p2],
        }),
        Box::new(Prismatic {
            name: "slider".into(),
            on_parent,
            on_child,
            triad_parent: [axis, p1, p2],
            triad_child: [axis, p1, p2],
        }),
        Box::new(Planar {
            name: "plane".into(),
            on_parent,
            on_child,
            normal_parent: axis,
            perp_child: [p1, p2],
        }),
        Box::new(PointOnLine {
            name: "line".into(),
            on_parent,
            on_child,
            perp_parent: [p1, p2],
        }),
    ]
}

#[test]
fn every_joints_jacobian_matches_central_differences() {
    for (parent, label) in [(0, "to the ground"), (1, "between two free bodies")] {
        let sys = System::new(
            vec![ground(), free("a", 1.0, 1e-3), free("b", 2.0, 3e-3)],
            vec![],
            joints(
                parent,
                2,
                Vec3::new(0.03, -0.02, 0.05),
                Vec3::new(0.3, 1.0, -0.4),
            ),
        );
        // both bodies moved and turned off the assembly: the residuals are not zero
        let states = vec![
            BodyState::at_rest(Pose::identity()),
            BodyState::at_rest(Pose {
                r: exp_so3(&Vec3::new(0.2, -0.4, 0.3)),
                p: Vec3::new(0.01, 0.02, -0.03),
            }),
            BodyState::at_rest(Pose {
                r: exp_so3(&Vec3::new(-0.3, 0.1, 0.5)),
                p: Vec3::new(-0.02, 0.04, 0.01),
            }),
        ];
        let m = sys.constraint_count();
        assert_eq!(m, 3 + 5 + 5 + 3 + 2);
        let (mut g, mut jac) = (DVector::zeros(m), DMatrix::zeros(m, sys.ndof));
        sys.constraints_eval(&states, &mut g, &mut jac);
        assert!(g.amax() > 1e-3, "the residuals are away from zero: {g}");
        let h = 1e-6;
        let mut worst: f64 = 0.0;
        for k in 0..sys.ndof {
            let mut dx = DVector::zeros(sys.ndof);
            dx[k] = h;
            let (mut gp, mut gm, mut scratch) = (
                DVector::zeros(m),
                DVector::zeros(m),
                DMatrix::zeros(m, sys.ndof),
            );
            sys.constraints_eval(&sys.moved(&states, &dx), &mut gp, &mut scratch);
            sys.constraints_eval(&sys.moved(&states, &(-dx)), &mut gm, &mut scratch);
            let fd = (gp - gm) / (2.0 * h);
            for i in 0..m {
                worst = worst.max((fd[i] - jac[(i, k)]).abs());
            }
        }
        // central differences err by O(h²) ≈ 1e-12 of entries of order 1
        assert!(
            worst < 1e-8,
            "{label}: Jacobian off central differences by {worst:.2e}"
        );
    }
}

/// Integrates `sys` from `states` for `t_end` s, returning the states every `dt`.
fn integrate(
    sys: &System,
    states: Vec<BodyState>,
    t_end: f64,
    dt: f64,
) -> Vec<(f64, Vec<BodyState>, f64)> {
    let opts = DynamicOptions {
        atol_m: 1e-9,
        atol_rad: 1e-9,
        h_max: 2e-3,
        ..Default::default()
    };
    let mut it = Integrator::new(sys, 0.0, states, opts);
    let mut out = Vec::new();
    let steps = (t_end / dt).round() as usize;
    for k in 1..=steps {
        let t = k as f64 * dt;
        it.advance_to(sys, t, "joints").unwrap();
        out.push((t, it.states.clone(), it.constraint_violation(sys)));
    }
    out
}

#[test]
fn a_slider_on_a_frictionless_incline_accelerates_at_g_sin_alpha() {
    let (g, alpha) = (9.81, 30f64.to_radians());
    let down = Vec3::new(alpha.cos(), -alpha.sin(), 0.0);
    // the joint's origin 0.1 m beside the centre of mass: the reaction's moment must be held
    let mut c = joints(0, 1, Vec3::new(0.0, 0.0, 0.1), down);
    let slider = c.remove(2);
    let sys = System::new(
        vec![ground(), free("block", 2.0, 1e-2)],
        vec![Box::new(Gravity {
            g: Vec3::new(0.0, -g, 0.0),
        })],
        vec![slider],
    );
    let run = integrate(
        &sys,
        vec![BodyState::at_rest(Pose::identity()); 2],
        0.5,
        0.05,
    );
    for (t, s, drift) in &run {
        let p = s[1].world_from_body.p;
        let along = p.dot(&down);
        let exact = 0.5 * g * alpha.sin() * t * t;
        assert!(
            (along - exact).abs() < 1e-6 * exact.max(1e-3),
            "at {t} s: {along} m along the incline, exact {exact} m"
        );
        assert!(
            (p - along * down).norm() < 1e-9,
            "at {t} s: off the axis by {:.2e} m",
            (p - along * down).norm()
        );
        assert!(
            log_so3(&s[1].world_from_body.r).norm() < 1e-9,
            "at {t} s: turned by {:.2e} rad",
            log_so3(&s[1].world_from_body.r).norm()
        );
        assert!(*drift < 1e-12, "at {t} s: constraint violation {drift:.2e}");
    }
}

/// A body whose centre of mass is held on a line (along x) by a point-on-line joint: gravity
/// with a component along the line slides it at that component, never off the line, and it
/// keeps spinning as it was set spinning (gravity has no moment about its centre of mass).
#[test]
fn a_point_on_a_line_slides_along_it_and_turns_freely() {
    let g = 9.81;
    let mut c = joints(0, 1, Vec3::zeros(), Vec3::x());
    let line = c.remove(4);
    assert_eq!(line.count(), 2);
    let gx = 0.3 * g;
    let sys = System::new(
        vec![ground(), free("foot", 1.2, 4e-3)],
        vec![Box::new(Gravity {
            g: Vec3::new(gx, -g, 0.2 * g),
        })],
        vec![line],
    );
    let (vx, w) = (0.1, Vec3::new(1.0, -2.0, 0.5));
    let start = BodyState {
        world_from_body: Pose::identity(),
        v: Vec3::new(vx, 0.0, 0.0),
        w,
    };
    let run = integrate(
        &sys,
        vec![BodyState::at_rest(Pose::identity()), start],
        0.5,
        0.05,
    );
    for (t, s, drift) in &run {
        let b = &s[1];
        let exact = Vec3::new(vx * t + 0.5 * gx * t * t, 0.0, 0.0);
        assert!(
            (b.world_from_body.p - exact).norm() < 1e-6,
            "at {t} s: at {:?}, exact {exact:?}",
            b.world_from_body.p
        );
        assert!(
            (b.w - w).norm() < 1e-6,
            "at {t} s: angular velocity {:?}",
            b.w
        );
        assert!(*drift < 1e-8, "at {t} s: off the line by {drift:e}");
    }
}

#[test]
fn a_body_held_in_a_plane_falls_in_it_and_spins_freely_about_the_normal() {
    let g = 9.81;
    let mut c = joints(0, 1, Vec3::zeros(), Vec3::z());
    let plane = c.remove(3);
    // gravity pushes out of the plane as well: only its in-plane part moves the body
    let sys = System::new(
        vec![ground(), free("tibia", 1.5, 4e-3)],
        vec![Box::new(Gravity {
            g: Vec3::new(0.0, -g, -0.5 * g),
        })],
        vec![plane],
    );
    let (vx, wz) = (0.2, 3.0);
    let start = BodyState {
        world_from_body: Pose::identity(),
        v: Vec3::new(vx, 0.0, 0.0),
        w: Vec3::new(0.0, 0.0, wz),
    };
    let run = integrate(
        &sys,
        vec![BodyState::at_rest(Pose::identity()), start],
        0.5,
        0.05,
    );
    for (t, s, drift) in &run {
        let b = &s[1];
        let exact = Vec3::new(vx * t, -0.5 * g * t * t, 0.0);
        assert!(
            (b.world_from_body.p - exact).norm() < 1e-6,
            "at {t} s: at {:?}, exact {exact:?}",
            b.world_from_body.p
        );
        assert!(
            (b.w - Vec3::new(0.0, 0.0, wz)).norm() < 1e-6,
            "at {t} s: angular velocity {:?}",
            b.w
        );
        let turned = log_so3(&b.world_from_body.r);
        assert!(
            turned.x.abs() < 1e-9 && turned.y.abs() < 1e-9,
            "at {t} s: tilted out of the plane by {turned:?}"
        );
        // the spin about the normal: the free rotation wz t (modulo a turn)
        let angle = turned.z.rem_euclid(2.0 * std::f64::consts::PI);
        let expected = (wz * t).rem_euclid(2.0 * std::f64::consts::PI);
        assert!(
            (angle - expected).abs() < 1e-6,
            "at {t} s: turned {angle} rad about the normal, expected {expected}"
        );
        assert!(*drift < 1e-12, "at {t} s: constraint violation {drift:.2e}");
    }
}

#[test]
fn a_ball_and_socket_pendulum_keeps_energy_and_vertical_angular_momentum() {
    let (m, l, ic, g) = (1.0, 0.5, 2e-3, 9.81);
    let theta0: f64 = 0.1;
    let ball = Spherical {
        name: "hip".into(),
        on_parent: Attachment {
            body: BodyId(0),
            local: Vec3::zeros(),
        },
        on_child: Attachment {
            body: BodyId(1),
            local: Vec3::new(0.0, l, 0.0),
        },
    };
    let sys = System::new(
        vec![ground(), free("bob", m, ic)],
        vec![Box::new(Gravity {
            g: Vec3::new(0.0, -g, 0.0),
        })],
        vec![Box::new(ball)],
    );
    let r = exp_so3(&Vec3::new(0.0, 0.0, theta0));
    let com = -(r * Vec3::new(0.0, l, 0.0));
    // first a planar swing: the compound pendulum's period
    let opts = DynamicOptions {
        atol_m: 1e-8,
        atol_rad: 1e-8,
        h_max: 2e-3,
        ..Default::default()
    };
    let mut it = Integrator::new(
        &sys,
        0.0,
        vec![
            BodyState::at_rest(Pose::identity()),
            BodyState::at_rest(Pose { r, p: com }),
        ],
        opts,
    );
    let mut crossings = Crossings::default();
    crossings.push(0.0, com.x);
    for k in 1..=5_000 {
        let t = k as f64 * 1e-3;
        it.advance_to(&sys, t, "spherical pendulum").unwrap();
        crossings.push(t, it.states[1].world_from_body.p.x);
        assert!(
            it.states[1].world_from_body.p.z.abs() < 1e-9,
            "the planar swing stays planar"
        );
    }
    let exact = compound_pendulum_period(ic + m * l * l, m, g, l, theta0);
    let (mean, periods) = crossings.mean_period();
    assert!(periods >= 3, "{periods} periods");
    assert!(
        (mean - exact).abs() / exact < 1e-4,
        "period {mean} s vs {exact} s"
    );
    // then spun about the vertical as well: a swing in three dimensions
    let w = Vec3::new(0.0, 4.0, 0.0);
    let start = BodyState {
        world_from_body: Pose { r, p: com },
        v: w.cross(&com),
        w,
    };
    let momentum = |s: &BodyState| (ic * s.w + m * s.world_from_body.p.cross(&s.v)).y;
    let mut it = Integrator::new(
        &sys,
        0.0,
        vec![BodyState::at_rest(Pose::identity()), start],
        opts,
    );
    let (e0, l0) = (
        it.kinetic_energy(&sys) + it.potential_energy(),
        momentum(&start),
    );
    let swing = m * g * l * (1.0 - theta0.cos()) + 0.5 * (ic + m * com.x * com.x) * w.y * w.y;
    let (mut worst_e, mut worst_l, mut worst_drift): (f64, f64, f64) = (0.0, 0.0, 0.0);
    for k in 1..=2_000 {
        it.advance_to(&sys, k as f64 * 1e-3, "spherical pendulum")
            .unwrap();
        worst_e = worst_e.max((it.kinetic_energy(&sys) + it.potential_energy() - e0).abs() / swing);
        worst_l = worst_l.max((momentum(&it.states[1]) - l0).abs() / l0.abs());
        worst_drift = worst_drift.max(it.constraint_violation(&sys));
    }
    assert!(
        worst_e < 1e-4,
        "energy error {worst_e:.2e} of the motion's energy"
    );
    assert!(
        worst_l < 1e-4,
        "vertical angular momentum error {worst_l:.2e}"
    );
    assert!(worst_drift < 1e-12, "joint drift {worst_drift:.2e} m");
    eprintln!("spherical pendulum: period {mean:.6} s (exact {exact:.6}), energy {worst_e:.1e}, momentum {worst_l:.1e}, drift {worst_drift:.1e} m");
}
