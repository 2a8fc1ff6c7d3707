//! The sphere contact (force/contact_sphere.rs; the patellar dome on the trochlea): its force
//! against the IMPACT law's closed form on a plane and on a condyle, and its Jacobians — K and
//! D, with damping and friction — against central differences between two moving free bodies.

mod common;
use common::free;
use genu_core::force::contact_sphere::SphereContact;
use genu_core::force::friction::Friction;
use genu_core::geometry::implant::{ImplantParams, Side};
use genu_core::geometry::implant_surface::CondyleSurface;
use genu_core::geometry::target::Target;
use genu_core::math::{exp_so3, Mat3, Vec3};
use genu_core::mech::{
    Body, BodyId, BodyState, EvalOptions, Loads, Motion, Pose, System, Workspace,
};
use genu_core::model::Model;
use nalgebra::DVector;

/// Table 9's patellofemoral law: 30 000 N/mm^1.5, e 1.5, C_max 60 N·s/mm, δ_max 0.1 mm.
fn contact(target: Target, b: usize, friction: Option<Friction>) -> SphereContact {
    SphereContact {
        name: "pf".into(),
        body_a: BodyId(1),
        centre: Vec3::new(0.002, -0.001, 0.0005),
        radius: 0.024,
        body_b: BodyId(b),
        target,
        k: 30_000.0 * 1e3f64.powf(1.5),
        e: 1.5,
        c_max: 60e3,
        d_max: 1e-4,
        friction,
    }
}

fn fixed(name: &str) -> Body {
    Body {
        name: name.into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    }
}

/// A 24 mm sphere 0.05 mm into a plane, at rest: F = K δ^1.5 (3 354 N/mm^1.5·…), the depth
/// and the contact point midway in the overlap, to 1e-12; lifted 1 µm off, no force.
#[test]
fn on_a_plane_the_force_is_k_delta_to_the_1_5() {
    let plane = Target::HalfSpace {
        point: Vec3::zeros(),
        normal: Vec3::y(),
    };
    let sys = System::new(
        vec![fixed("plane"), free("patella", 0.05, 1e-5)],
        vec![Box::new(SphereContact {
            body_b: BodyId(0),
            ..contact(plane, 0, None)
        })],
        vec![],
    );
    let mut out = vec![0.0; 5];
    for (delta, expect) in [(0.05e-3, 30_000.0 * 0.05f64.powf(1.5)), (-1e-6, 0.0)] {
        let c = Vec3::new(0.002, -0.001, 0.0005);
        let states = vec![
            BodyState::at_rest(Pose::identity()),
            BodyState::at_rest(Pose {
                r: Mat3::identity(),
                p: Vec3::new(0.01, 0.024 - delta, 0.0) - c,
            }),
        ];
        let mut loads = Loads::new(sys.ndof, false);
        sys.evaluate(
            &mut Workspace::new(&sys),
            &states,
            EvalOptions::QUASI_STATIC,
            &mut loads,
            &mut out,
        );
        assert!(
            (out[0] - expect).abs() < 1e-12 * expect.max(1.0),
            "{} N vs {expect}",
            out[0]
        );
        assert!(
            (loads.q[1] - expect).abs() < 1e-12 * expect.max(1.0),
            "pushed up"
        );
        if expect > 0.0 {
            assert!((out[1] - 0.05).abs() < 1e-12);
            assert!((out[3] - (-0.025)).abs() < 1e-9, "point y {} mm", out[3]);
        }
    }
}

/// K and D of the contact between a sphere and a condyle on two free bodies (curved: F H
/// matters), the damping ramp and friction active: central differences at 1e-8 m / 1e-8 rad
/// and 1e-8 m/s agree to 1e-6 and 1e-5 of the largest entry — K at rest (the terms the law
/// leaves out, the rate's and the slip's own dependence on the pose, vanish there), D moving
/// and slipping.
#[test]
fn jacobians_match_central_differences() {
    let condyle = CondyleSurface::new(&ImplantParams::default(), Side::Medial);
    let friction = Friction {
        mu_static: 0.03,
        mu_dynamic: 0.01,
        v_static: 1e-3,
        v_dynamic: 10e-3,
    };
    let target = Target::Condyle {
        surface: condyle,
        frame: Pose::identity(),
    };
    let sys = System::new(
        vec![free("femur", 8.0, 0.1), free("patella", 0.05, 1e-5)],
        vec![Box::new(contact(target, 0, Some(friction)))],
        vec![],
    );
    let ((px, py), _) = ImplantParams::default().profile(20.0);
    let n = Vec3::new(
        -(20f64.to_radians().sin()),
        -(20f64.to_radians().cos()),
        0.0,
    );
    // the sphere's centre 24 mm − 0.04 mm out along the normal at 20° of the profile
    let centre = Vec3::new(px, py, 22.0) * 1e-3 + n * (0.024 - 0.04e-3);
    let c_local = Vec3::new(0.002, -0.001, 0.0005);
    let r_p = exp_so3(&Vec3::new(0.1, -0.2, 0.3));
    let states = vec![
        BodyState {
            world_from_body: Pose::identity(),
            v: Vec3::new(0.001, -0.002, 0.0005),
            w: Vec3::new(0.01, 0.02, -0.03),
        },
        BodyState {
            world_from_body: Pose {
                r: r_p,
                p: centre - r_p * c_local,
            },
            v: Vec3::new(0.004, 0.001, -0.002),
            w: Vec3::new(-0.3, 0.2, 0.1),
        },
    ];
    let opts = EvalOptions::DYNAMIC;
    let mut ws = Workspace::new(&sys);
    let mut out = vec![0.0; 5];
    let mut eval = |s: &[BodyState], jac: bool| {
        let mut l = Loads::new(sys.ndof, jac);
        sys.evaluate(&mut ws, s, opts, &mut l, &mut out);
        (l, out.clone())
    };
    let at_rest: Vec<BodyState> = states
        .iter()
        .map(|s| BodyState::at_rest(s.world_from_body))
        .collect();
    let (l, o) = eval(&at_rest, true);
    assert!(o[0] > 50.0 && o[1] > 0.03, "in contact: {o:?}");
    let (lm, _) = eval(&states, true);
    let h = 1e-8;
    let (mut wk, mut wd) = (0.0f64, 0.0f64);
    for j in 0..sys.ndof {
        let mut dx = DVector::zeros(sys.ndof);
        dx[j] = h;
        let (p, _) = eval(&sys.moved(&at_rest, &dx), false);
        let (m, _) = eval(&sys.moved(&at_rest, &(-dx)), false);
        wk = wk.max(((&p.q - &m.q) / (2.0 * h) - l.k.column(j)).amax());
        let mut v = sys.velocities(&states);
        v[j] += h;
        let mut sp = states.clone();
        sys.set_velocities(&mut sp, &v);
        v[j] -= 2.0 * h;
        let mut sm = states.clone();
        sys.set_velocities(&mut sm, &v);
        let ((p, _), (m, _)) = (eval(&sp, false), eval(&sm, false));
        wd = wd.max(((&p.q - &m.q) / (2.0 * h) - lm.d.column(j)).amax());
    }
    assert!(
        wk < 1e-6 * l.k.amax(),
        "K off by {wk:.3e} (largest {:.3e})",
        l.k.amax()
    );
    assert!(lm.d.amax() > 1e3, "damping and friction act");
    assert!(
        wd < 1e-5 * lm.d.amax(),
        "D off by {wd:.3e} (largest {:.3e})",
        lm.d.amax()
    );
}

/// The model file's patellofemoral contact: a sphere on an ellipsoidal patella against the
/// built-in trochlea's closed form, 0.03 mm into the groove's bottom at the anterior flange:
/// 30 000 N/mm^1.5 × 0.03^1.5 along the groove's normal (+x there), to 1e-9; and its mistakes
/// reported at their fields.
#[test]
fn a_patellar_dome_on_the_trochlea_through_the_model() {
    let model = |centre_x: f64, extra: &str| {
        format!(
            r#"[model]
name = "pf"
side = "left"
femur_frame = "femur"
tibia_frame = "patella"

[[body]]
name = "femur"
motion = "fixed"
mesh = "builtin:trochlea"
visual = true

[[body]]
name = "patella"
ellipsoid_mm = [10.0, 20.0, 20.0]
density_kg_m3 = 2740
position_mm = [60.0, 10.0, 0.0]

[[contact]]
name = "pf"
law = "hertz"
geometry = "sphere"
sampled = "patella"
target = "femur"
sphere = {{ centre_mm = [{centre_x}, 0.0, 0.0], radius_mm = 24.0 }}
stiffness_n_per_mm_e = 30000
exponent = 1.5
{extra}"#
        )
    };
    let load = |t: &str| {
        Model::from_str_with(t, "pf.toml", std::path::Path::new("."), &Default::default())
            .map_err(|e| e.to_string())
    };
    let m = load(&model(-6.03, "")).unwrap();
    let sys = &m.system;
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    sys.evaluate(
        &mut Workspace::new(sys),
        &m.assembly,
        EvalOptions::QUASI_STATIC,
        &mut loads,
        &mut out,
    );
    let expect = 30_000.0 * 0.03f64.powf(1.5);
    assert!(
        (out[0] - expect).abs() < 1e-9 * expect,
        "{} N vs {expect} N",
        out[0]
    );
    assert!(
        (loads.q[0] - expect).abs() < 1e-9 * expect,
        "along +x: {}",
        loads.q
    );
    assert!((out[1] - 0.03).abs() < 1e-9);
    // the centre 1 mm under the groove's bottom, in the bone
    let e = load(&model(-31.0, "")).map(|_| ()).unwrap_err();
    assert!(
        e.contains("contact[0].sphere.centre_mm: the sphere's centre lies 1.00 mm inside 'femur' at assembly"),
        "{e}"
    );
    let e = load(&model(-6.03, "sample_direction = [1.0, 0.0, 0.0]"))
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("contact[0].sample_direction: a sphere contact has no sampled surface"),
        "{e}"
    );
    let e = load(&model(-6.03, "").replace("law = \"hertz\"", "law = \"foundation\""))
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("contact[0].law: a sphere contact takes the 'hertz' law, found 'foundation'"),
        "{e}"
    );
    let e = load(&model(-6.03, "").replace("sphere = {", "spherex = {"))
        .map(|_| ())
        .unwrap_err();
    assert!(e.contains("spherex"), "{e}");
    // the groove's closed form scales alike along its three axes only
    let e = load(&model(-6.03, "").replace(
        "mesh = \"builtin:trochlea\"\n",
        "mesh = \"builtin:trochlea\"\nmesh_scale = [1.2, 1.0, 1.2]\n",
    ))
    .map(|_| ())
    .unwrap_err();
    assert!(
        e.contains("contact[0].target: the trochlea's closed form takes an implant scaled alike along its three axes; body 'femur' has mesh_scale [1.2, 1, 1.2]"),
        "{e}"
    );
    // sampled and target welded into one body
    let e = load(&model(-6.03, "").replace("target = \"femur\"", "target = \"patella\""))
        .map(|_| ())
        .unwrap_err();
    assert!(
        e.contains("contact[0].target: sampled and target bodies are welded together"),
        "{e}"
    );
}
