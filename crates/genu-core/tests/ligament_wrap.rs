//! A ligament whose path wraps a cylinder fixed to a third body (force/ligament.rs, the
//! shared path of force/path.rs): its length is the cable's closed form, its tension the
//! Blankevoort law of that length, the obstacle takes what the cable leaves, and its Jacobian
//! blocks (the length's and the damping's) match central differences.

mod common;
use common::{free, ground};
use genu_core::force::ligament::{tension, Ligament};
use genu_core::force::path::{PathState, Wrap};
use genu_core::force::{Attachment, EvalContext};
use genu_core::geometry::wrap::{WrapCylinder, WrapObstacle};
use genu_core::math::{exp_so3, Vec3};
use genu_core::mech::{BodyId, BodyState, EvalOptions, Loads, Pose, System, Workspace};
use nalgebra::DVector;

fn at(body: usize, x: f64, y: f64, z: f64) -> Attachment {
    Attachment {
        body: BodyId(body),
        local: Vec3::new(x, y, z),
    }
}

/// Origin on body 1, insertion on body 3, the cylinder (radius `r`, its axis the obstacle
/// frame's z) on body 2.
fn ligament(r: f64, l0: f64, obstacle: Pose) -> Ligament {
    Ligament {
        name: "MCL".into(),
        k: 2500.0,
        l0,
        eps_l: 0.03,
        damping: 500.0,
        eps_damp: 0.01,
        path: vec![at(1, 0.0, 0.1, 0.0), at(3, 0.0, -0.1, 0.0)],
        wrap: Some(Wrap {
            segment: 0,
            body: BodyId(2),
            body_from_obstacle: obstacle,
            obstacle: WrapObstacle::Cylinder(WrapCylinder {
                radius: r,
                sense: 1.0,
            }),
        }),
    }
}

fn system(lig: Ligament) -> System {
    System::new(
        vec![
            ground(),
            free("femur", 8.0, 0.1),
            free("condyle", 2.0, 0.02),
            free("tibia", 3.0, 0.05),
        ],
        vec![Box::new(lig)],
        vec![],
    )
}

/// With every body at the origin, the path from (0, 0.1, 0) to (0, −0.1, 0) around a 50 mm
/// cylinder on the z axis is two tangents √(ρ² − R²) and the arc R (π − 2 acos(R/ρ)); at 5 %
/// strain its tension is the Blankevoort law's, and the three bodies' forces sum to zero.
#[test]
fn the_wrapped_length_and_tension_are_the_closed_forms() {
    let (r, rho) = (0.05f64, 0.1f64);
    let want =
        2.0 * (rho * rho - r * r).sqrt() + r * (std::f64::consts::PI - 2.0 * (r / rho).acos());
    let l0 = want / 1.05;
    let sys = system(ligament(r, l0, Pose::identity()));
    let states = vec![BodyState::at_rest(Pose::identity()); 4];
    let ctx = EvalContext::new(&sys.bodies, &states, EvalOptions::QUASI_STATIC);
    let mut out = vec![0.0; 3];
    let mut loads = Loads::new(sys.ndof, true);
    sys.evaluate(
        &mut Workspace::new(&sys),
        &states,
        EvalOptions::QUASI_STATIC,
        &mut loads,
        &mut out,
    );
    assert!(
        (out[2] * 1e-3 - want).abs() < 1e-12,
        "{} mm vs {} mm",
        out[2],
        want * 1e3
    );
    assert!((out[1] - 0.05).abs() < 1e-12);
    let f = tension(2500.0, 0.03, 0.05).0;
    assert!((out[0] - f).abs() < 1e-9 * f, "{} N vs {f} N", out[0]);
    // the forces on the three bodies balance (a massless cable)
    let net: Vec3 = (0..3)
        .map(|b| Vec3::new(loads.q[6 * b], loads.q[6 * b + 1], loads.q[6 * b + 2]))
        .sum();
    assert!(net.norm() < 1e-9 * f, "{net}");
    // the origin is pulled along its tangent, toward the cylinder's +x side
    let sys_lig = ligament(r, l0, Pose::identity());
    let pts: Vec<_> = sys_lig.path.iter().map(|a| ctx.point(a)).collect();
    let ps = PathState::new(&ctx, &pts, sys_lig.wrap.as_ref());
    assert!(
        (ps.wrapped.as_ref().unwrap().arc - (std::f64::consts::PI - 2.0 * (r / rho).acos())).abs()
            < 1e-12
    );
}

/// K and D of the wrapped ligament (strained, damping on) against central differences of its
/// generalised forces, every body turned. At rest, where the rate's own change with the pose
/// (∂(dl/dt)/∂q, left out of K for every path) vanishes; D is then −c G Gᵀ exactly.
#[test]
fn the_wrapped_ligament_s_jacobian_matches_central_differences() {
    let obstacle = Pose {
        r: exp_so3(&Vec3::new(0.05, -0.1, 0.02)),
        p: Vec3::new(0.005, 0.0, 0.0),
    };
    let sys = system(ligament(0.05, 0.19, obstacle));
    let pose = |r: [f64; 3], p: [f64; 3], v: [f64; 3], w: [f64; 3]| BodyState {
        world_from_body: Pose {
            r: exp_so3(&Vec3::from(r)),
            p: Vec3::from(p),
        },
        v: Vec3::from(v),
        w: Vec3::from(w),
    };
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        pose([0.1, -0.05, 0.2], [0.01, 0.02, -0.01], [0.0; 3], [0.0; 3]),
        pose([-0.02, 0.03, -0.1], [0.0, 0.0, 0.005], [0.0; 3], [0.0; 3]),
        pose([-0.2, 0.1, 0.05], [0.02, -0.01, 0.0], [0.0; 3], [0.0; 3]),
    ];
    let n = sys.ndof;
    let opts = EvalOptions::DYNAMIC;
    let mut ws = Workspace::new(&sys);
    let mut out = vec![0.0; 3];
    let mut eval = |s: &[BodyState], jac: bool| {
        let mut l = Loads::new(n, jac);
        sys.evaluate(&mut ws, s, opts, &mut l, &mut out);
        (l, out.clone())
    };
    let (l, o) = eval(&states, true);
    assert!(
        o[1] > 0.07 && o[0] > 100.0,
        "strained in the linear region: {o:?}"
    );
    let h = 1e-7;
    let (mut wk, mut wd) = (0.0f64, 0.0f64);
    for j in 0..n {
        let mut dx = DVector::zeros(n);
        dx[j] = h;
        let (p, _) = eval(&sys.moved(&states, &dx), false);
        let (m, _) = eval(&sys.moved(&states, &(-dx)), false);
        wk = wk.max(((&p.q - &m.q) / (2.0 * h) - l.k.column(j)).amax());
        let mut v = sys.velocities(&states);
        v[j] += h;
        let mut sp = states.clone();
        sys.set_velocities(&mut sp, &v);
        v[j] -= 2.0 * h;
        let mut sm = states.clone();
        sys.set_velocities(&mut sm, &v);
        let ((p, _), (m, _)) = (eval(&sp, false), eval(&sm, false));
        wd = wd.max(((&p.q - &m.q) / (2.0 * h) - l.d.column(j)).amax());
    }
    assert!(
        wk < 1e-5 * l.k.amax(),
        "K off by {wk:.3e} (largest {:.3e})",
        l.k.amax()
    );
    assert!(
        wd < 1e-5 * l.d.amax(),
        "D off by {wd:.3e} (largest {:.3e})",
        l.d.amax()
    );
}

/// Mid-run, the insertion moved inside the cylinder (the tibia 80 mm up: the insertion at
/// 20 mm from the axis of the 50 mm cylinder): the cable has no path around it. Slack along
/// the straight segment (120 mm, l0 200 mm) the bundle pulls nothing, with every output and
/// load finite and its length the straight one; taut along it (l0 100 mm) its strain is NaN,
/// which the solvers' finiteness check reports naming the element.
#[test]
fn an_end_inside_the_obstacle_passes_straight_only_while_slack() {
    let mut states = vec![BodyState::at_rest(Pose::identity()); 4];
    states[3].world_from_body.p = Vec3::new(0.0, 0.08, 0.0);
    for (l0, slack) in [(0.2, true), (0.1, false)] {
        let sys = system(ligament(0.05, l0, Pose::identity()));
        let mut out = vec![0.0; 3];
        let mut loads = Loads::new(sys.ndof, true);
        sys.evaluate(
            &mut Workspace::new(&sys),
            &states,
            EvalOptions::DYNAMIC,
            &mut loads,
            &mut out,
        );
        let finite = out.iter().all(|x| x.is_finite());
        assert_eq!(finite, slack, "l0 {l0} m: outputs {out:?}");
        if slack {
            assert_eq!(out[0], 0.0);
            assert!((out[2] - 120.0).abs() < 1e-9, "{} mm", out[2]);
            assert!((out[1] - (0.12 - l0) / l0).abs() < 1e-12);
            assert!(loads.q.iter().all(|&x| x == 0.0));
            assert!(loads.k.iter().chain(loads.d.iter()).all(|&x| x == 0.0));
            assert_eq!(loads.energy, 0.0);
        }
    }
}
