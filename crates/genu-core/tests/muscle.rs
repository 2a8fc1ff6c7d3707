//! A muscle group driven by one controller (force/muscle.rs): its Jacobian blocks — K, D, ∂Q/∂z
//! and the integral's ∂ż/∂Δ — against central differences on two muscles (one straight, one
//! over a via point) between two free bodies, and a hanging mass lifted by one vertical muscle
//! to a setpoint that moves, against Runge–Kutta on the same equations.

mod common;
use common::{free, ground};
use genu_core::control::controller::{Controller, Sensor};
use genu_core::control::pid::{Pid, PidGains};
use genu_core::control::trajectory::Quintic;
use genu_core::force::gravity::Gravity;
use genu_core::force::muscle::{Muscle, MuscleGroup};
use genu_core::force::path::{PathState, Wrap};
use genu_core::force::Attachment;
use genu_core::geometry::wrap::{WrapCylinder, WrapEllipsoid, WrapObstacle};
use genu_core::math::{exp_so3, Vec3};
use genu_core::mech::{BodyId, BodyState, EvalOptions, Loads, Pose, System, Workspace};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};
use nalgebra::DVector;

fn at(body: usize, x: f64, y: f64, z: f64) -> Attachment {
    Attachment {
        body: BodyId(body),
        local: Vec3::new(x, y, z),
    }
}

fn gains(kp: f64, ki: f64, kd: f64) -> PidGains {
    PidGains {
        kp_n_per_mm: kp,
        ki_n_per_mm_s: ki,
        kd_n_s_per_mm: kd,
    }
}

#[test]
fn the_group_s_jacobian_blocks_match_central_differences() {
    group_jacobian_matches(WrapObstacle::Cylinder(WrapCylinder {
        radius: 0.075,
        sense: -1.0,
    }));
    // the ellipsoid's path: a geodesic by shooting, its Hessian from the shooting's variations
    group_jacobian_matches(WrapObstacle::Ellipsoid(WrapEllipsoid {
        semi_axes: Vec3::new(0.075, 0.07, 0.2),
    }));
}

/// The group's blocks against central differences, its third muscle over `obstacle` on the
/// femur.
fn group_jacobian_matches(obstacle: WrapObstacle) {
    // the pelvis (body 1) carries the sensor and both origins, the patella (body 2) both
    // insertions; one muscle runs over a via point on the ground
    let controller = Controller {
        sensor: Sensor {
            point: at(1, 0.0, -0.05, 0.02),
            axis: Vec3::y(),
        },
        setpoint: Quintic {
            from: 0.9,
            to: 0.6,
            t0: 0.5,
            t1: 2.7,
        },
        pid: Pid::new(gains(3.0, 5.0, 3.0), 2147.0).unwrap(),
    };
    let group = MuscleGroup {
        name: "quadriceps".into(),
        controller,
        pcsa_ref_mm2: 2147.0,
        muscles: vec![
            Muscle {
                name: "vmed".into(),
                path: vec![at(1, 0.02, -0.1, 0.01), at(2, 0.0, 0.02, 0.0)],
                wrap: None,
                pcsa_mm2: 2060.0,
            },
            Muscle {
                name: "rf".into(),
                path: vec![
                    at(1, -0.02, -0.08, 0.0),
                    at(0, 0.05, 0.45, 0.0),
                    at(2, 0.01, 0.02, -0.01),
                ],
                wrap: None,
                pcsa_mm2: 1350.0,
            },
            // over an obstacle on a third body (the femur)
            Muscle {
                name: "vint".into(),
                path: vec![at(1, 0.03, -0.1, 0.0), at(2, 0.0, 0.03, 0.005)],
                wrap: Some(Wrap {
                    segment: 0,
                    body: BodyId(3),
                    body_from_obstacle: Pose {
                        r: exp_so3(&Vec3::new(0.05, -0.1, 0.02)),
                        p: Vec3::new(0.005, 0.0, 0.0),
                    },
                    obstacle,
                }),
                pcsa_mm2: 1670.0,
            },
        ],
    };
    let group_copy = group.clone();
    let sys = System::new(
        vec![
            ground(),
            free("pelvis", 29.3, 0.3),
            free("patella", 0.02, 1e-6),
            free("femur", 8.0, 0.1),
        ],
        vec![Box::new(group)],
        vec![],
    );
    assert_eq!(sys.naux(), 1);
    assert_eq!(
        sys.output_names(),
        vec![
            "quadriceps_pid_error_mm",
            "quadriceps_pid_force_N",
            "quadriceps_pid_clamped",
            "quadriceps_wrap_N",
            "quadriceps_vmed_N",
            "quadriceps_rf_N",
            "quadriceps_vint_N"
        ]
    );
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState {
            world_from_body: Pose {
                r: exp_so3(&Vec3::new(0.1, -0.05, 0.2)),
                p: Vec3::new(0.01, 0.75, -0.01),
            },
            v: Vec3::new(0.02, -0.3, 0.01),
            w: Vec3::new(0.2, -0.4, 0.3),
        },
        BodyState {
            world_from_body: Pose {
                r: exp_so3(&Vec3::new(-0.2, 0.1, 0.05)),
                p: Vec3::new(0.06, 0.4, 0.0),
            },
            v: Vec3::new(0.1, 0.0, -0.05),
            w: Vec3::new(-0.5, 0.2, 0.1),
        },
        BodyState {
            world_from_body: Pose {
                r: exp_so3(&Vec3::new(0.02, 0.03, -0.3)),
                p: Vec3::new(0.0, 0.5, 0.0),
            },
            v: Vec3::new(0.0, -0.2, 0.03),
            w: Vec3::new(0.1, 0.3, -0.2),
        },
    ];
    // the third muscle wraps, and its force on the femur is what the cable leaves: the
    // three bodies' forces sum to zero (a massless cable)
    {
        let ctx = genu_core::force::EvalContext::new(&sys.bodies, &states, EvalOptions::DYNAMIC);
        let m = &group_copy.muscles[2];
        let pts: Vec<_> = m.path.iter().map(|a| ctx.point(a)).collect();
        let path = PathState::new(&ctx, &pts, m.wrap.as_ref());
        let w = path.wrapped.as_ref().unwrap();
        assert!(w.arc > 0.3, "the cable should wrap: {} rad", w.arc);
        let net: Vec3 = path.unit_forces(&pts).iter().map(|u| u.2).sum();
        assert!(net.norm() < 1e-12, "{net}");
    }
    let n = sys.ndof;
    let opts = EvalOptions::DYNAMIC.at(1.4);
    let mut ws = Workspace::new(&sys);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    let mut eval = |s: &[BodyState], i: f64, jac: bool| {
        let mut l = Loads::with_aux(n, 1, jac);
        sys.evaluate_with_aux(&mut ws, s, &[i], opts, &mut l, &mut out);
        (l, out.clone())
    };
    let integral = 0.01;
    let (l, o) = eval(&states, integral, true);
    assert_eq!(o[2], 0.0, "inside the output range: {o:?}");
    assert!(o[1] > 100.0, "{o:?}");
    assert!(
        (o[4] / o[5] - 2060.0 / 1350.0).abs() < 1e-12,
        "shares by PCSA"
    );
    assert!((o[6] / o[4] - 1670.0 / 2060.0).abs() < 1e-12);
    // the wrapped tendon's pull on the femur: its tension times the turn of its direction
    assert!(o[3] > 0.1 * o[6] && o[3] < 2.0 * o[6], "{o:?}");
    let h = 1e-7;
    let scale = l.q.amax();
    let mut worst = [0.0f64; 4];
    for j in 0..n {
        let mut dx = DVector::zeros(n);
        dx[j] = h;
        let (p, _) = eval(&sys.moved(&states, &dx), integral, false);
        let (m, _) = eval(&sys.moved(&states, &(-dx)), integral, false);
        let fd = (&p.q - &m.q) / (2.0 * h);
        worst[0] = worst[0].max((fd - l.k.column(j)).amax());
        let fdr = (p.aux_rate[0] - m.aux_rate[0]) / (2.0 * h);
        worst[3] = worst[3].max((fdr - l.aux_q[(0, j)]).abs());
        let mut v = sys.velocities(&states);
        v[j] += h;
        let mut sp = states.clone();
        sys.set_velocities(&mut sp, &v);
        v[j] -= 2.0 * h;
        let mut sm = states.clone();
        sys.set_velocities(&mut sm, &v);
        let ((p, _), (m, _)) = (eval(&sp, integral, false), eval(&sm, integral, false));
        worst[1] = worst[1].max(((&p.q - &m.q) / (2.0 * h) - l.d.column(j)).amax());
    }
    let (p, _) = eval(&states, integral + h, false);
    let (m, _) = eval(&states, integral - h, false);
    worst[2] = ((&p.q - &m.q) / (2.0 * h) - l.q_z.column(0)).amax();
    // entries of order 1e3–1e5 (N/m, N·s/m, N/(m·s)): central differences at 1e-7 err by
    // ≈ 1e-6 of them
    let sizes = [l.k.amax(), l.d.amax(), l.q_z.amax(), 1.0];
    for (k, what) in ["K", "D", "∂Q/∂z", "∂ż/∂Δ"].iter().enumerate() {
        assert!(
            worst[k] < 1e-5 * sizes[k].max(1.0),
            "{what}: off central differences by {:.3e} (largest entry {:.3e}; |Q| {scale:.3e})",
            worst[k],
            sizes[k]
        );
    }
}

/// A 2 kg mass hung from a fixed anchor 1 m above by one vertical muscle whose controller
/// brings it from 0 to 0.1 m along a quintic over 1 s (K_p 1 N/mm, K_i 1 N/(mm·s), K_d
/// 0.1 N·s/mm; a 500 mm² muscle, 5–500 N, never clamped here): its height and integral match
/// classical Runge–Kutta on y'' = (T − m g)/m, İ = e at 10 µs, to 1e-6.
#[test]
fn a_muscle_lifts_a_mass_to_its_setpoint_as_runge_kutta_says() {
    let (m, g) = (2.0, 9.81);
    let pid = Pid::new(gains(1.0, 1.0, 0.1), 500.0).unwrap();
    let setpoint = Quintic {
        from: 0.0,
        to: 0.1,
        t0: 0.0,
        t1: 1.0,
    };
    let group = MuscleGroup {
        name: "lift".into(),
        controller: Controller {
            sensor: Sensor {
                point: at(1, 0.0, 0.0, 0.0),
                axis: Vec3::y(),
            },
            setpoint,
            pid,
        },
        pcsa_ref_mm2: 500.0,
        muscles: vec![Muscle {
            name: "m".into(),
            path: vec![at(0, 0.0, 1.0, 0.0), at(1, 0.0, 0.0, 0.0)],
            wrap: None,
            pcsa_mm2: 500.0,
        }],
    };
    let sys = System::new(
        vec![ground(), free("mass", m, 1e-3)],
        vec![
            Box::new(Gravity {
                g: Vec3::new(0.0, -g, 0.0),
            }),
            Box::new(group),
        ],
        vec![],
    );
    let rk4 = |t_end: f64| {
        let rate = |t: f64, x: [f64; 3]| {
            let (qd, qd_rate, _) = setpoint.at(t);
            let (e, e_rate) = (qd - x[0], qd_rate - x[1]);
            let o = pid.output(e, e_rate, x[2]);
            [x[1], o.force_n / m - g, pid.integral_rate(e, &o)]
        };
        let (mut x, dt) = ([0.0f64; 3], 1e-5);
        let steps = (t_end / dt).round() as usize;
        for s in 0..steps {
            let t = s as f64 * dt;
            let add = |a: [f64; 3], b: [f64; 3], c: f64| {
                [a[0] + c * b[0], a[1] + c * b[1], a[2] + c * b[2]]
            };
            let k1 = rate(t, x);
            let k2 = rate(t + dt / 2.0, add(x, k1, dt / 2.0));
            let k3 = rate(t + dt / 2.0, add(x, k2, dt / 2.0));
            let k4 = rate(t + dt, add(x, k3, dt));
            for j in 0..3 {
                x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
        }
        x
    };
    let opts = DynamicOptions {
        atol_m: 1e-9,
        atol_rad: 1e-9,
        h_max: 2e-3,
        ..Default::default()
    };
    let start = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose::identity()),
    ];
    let mut it = Integrator::new(&sys, 0.0, start, opts);
    for t in [0.25, 0.5, 1.0, 2.0] {
        it.advance_to(&sys, t, "lift").unwrap();
        let x = rk4(t);
        let (y, i) = (it.states[1].world_from_body.p.y, it.aux[0]);
        assert!(
            (y - x[0]).abs() < 1e-6,
            "at {t} s: y = {y} m, Runge–Kutta {} m",
            x[0]
        );
        assert!(
            (i - x[2]).abs() < 1e-6,
            "at {t} s: I = {i} m·s, Runge–Kutta {} m·s",
            x[2]
        );
        // outputs: not clamped, the muscle's tension the controller's force
        let o = &it.outputs[sys.output_offsets[1]..];
        assert_eq!(o[2], 0.0, "not clamped: {o:?}");
        assert!(o[1] > 5.0 && (o[1] - o[4]).abs() < 1e-12, "{o:?}");
        assert_eq!(o[3], 0.0, "no wrapping obstacle");
    }
    // and it is closing on the setpoint (2.7 mm short at 2 s: the integral's slow mode,
    // about a second, as Runge–Kutta has it too)
    let y = it.states[1].world_from_body.p.y;
    assert!((y - 0.1).abs() < 5e-3 && y > 0.09, "at 2 s: y = {y} m");
}

/// The controller's ideal limit in the quasi-static solver: the 2 kg mass hung by one group of
/// three muscles (strands from three points above, so that it neither swings nor turns), its
/// force an unknown that holds the mass on the setpoint — at 0.3, 0.5 and 1 s the mass sits
/// at the setpoint's height (to 1e-9 m) and the strands' vertical pull is m g (to the solver's
/// 1e-3 N).
#[test]
fn in_its_ideal_limit_the_muscle_holds_the_setpoint_with_the_weight() {
    use genu_core::solve::quasi_static::{StaticOptions, StaticSolver};
    let (m, g) = (2.0, 9.81);
    let setpoint = Quintic {
        from: 0.0,
        to: 0.1,
        t0: 0.0,
        t1: 1.0,
    };
    let strand = |name: &str, top: (f64, f64), bottom: (f64, f64), pcsa: f64| Muscle {
        name: name.into(),
        path: vec![at(0, top.0, 1.0, top.1), at(1, bottom.0, 0.0, bottom.1)],
        wrap: None,
        pcsa_mm2: pcsa,
    };
    let group = MuscleGroup {
        name: "lift".into(),
        controller: Controller {
            sensor: Sensor {
                point: at(1, 0.0, 0.0, 0.0),
                axis: Vec3::y(),
            },
            setpoint,
            pid: Pid::new(gains(1.0, 1.0, 0.1), 500.0).unwrap(),
        },
        pcsa_ref_mm2: 500.0,
        muscles: vec![
            strand("a", (0.1, 0.0), (0.02, 0.0), 500.0),
            strand("b", (-0.05, 0.087), (-0.01, 0.017), 400.0),
            strand("c", (-0.05, -0.087), (-0.01, -0.017), 300.0),
        ],
    };
    let sys = System::new(
        vec![ground(), free("mass", m, 1e-3)],
        vec![
            Box::new(Gravity {
                g: Vec3::new(0.0, -g, 0.0),
            }),
            Box::new(group),
        ],
        vec![],
    );
    assert_eq!(sys.naux(), 1);
    let mut solver = StaticSolver::new(&sys, StaticOptions::default());
    let mut states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose::identity()),
    ];
    let names = sys.output_names();
    for t in [0.3, 0.5, 1.0] {
        solver
            .solve(&sys, &mut states, None, t, ("lift", &format!("t = {t} s")))
            .unwrap();
        let s = &states[1].world_from_body;
        assert!(
            (s.p.y - setpoint.at(t).0).abs() < 1e-9,
            "at {t} s: {} m",
            s.p.y
        );
        let f = |n: &str| solver.outputs[names.iter().position(|x| x == n).unwrap()];
        assert!(
            f("lift_pid_error_mm").abs() < 1e-6,
            "error {} mm",
            f("lift_pid_error_mm")
        );
        // the strands' vertical pull is the weight
        let mut up = 0.0;
        for (n, top) in [
            ("a", (0.1, 0.0)),
            ("b", (-0.05, 0.087)),
            ("c", (-0.05, -0.087)),
        ] {
            let local = match n {
                "a" => Vec3::new(0.02, 0.0, 0.0),
                "b" => Vec3::new(-0.01, 0.0, 0.017),
                _ => Vec3::new(-0.01, 0.0, -0.017),
            };
            let low = s.apply(&local);
            let dir = (Vec3::new(top.0, 1.0, top.1) - low).normalize();
            up += f(&format!("lift_{n}_N")) * dir.y;
        }
        // within the solver's force tolerance (1e-3 N)
        assert!((up - m * g).abs() < 1e-3, "at {t} s: {up} N up");
    }
}
