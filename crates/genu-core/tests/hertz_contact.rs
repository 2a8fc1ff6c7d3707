//! Hertz-type contact against analytic solutions.
//!
//! * A rigid sphere pressed δ into a plane gives F = K δ^e to within the interpolation's
//!   error (the depth's quartic term, O(h⁴/R³)): below 1% at the TKA's 1 mm grid for the
//!   pair's sharpest radius (20 mm) and a small (10 µm) penetration, where it is largest.
//! * Halving the TKA's 1 mm grid must change F by less than 1% (it changes it by far less), and
//!   the worst error over positions within a cell falls with the spacing.
//! * Sliding the sphere across cells, the force stays constant (no jumps at cell borders).
//! * Above the plane, the clearance is the gap.
//! * A 4 kg body dropped on the contact with the thesis's stiff parameters settles, under the
//!   dynamic solver at millisecond-scale steps, at the static penetration (m g / K)^(1/e).

mod common;
use common::free;
use genu_core::force::contact_hertz::{HertzContact, HertzParams};
use genu_core::force::gravity::Gravity;
use genu_core::force::ContactPair;
use genu_core::geometry::height_grid::HeightGrid;
use genu_core::geometry::target::Target;
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::BodyId;
use genu_core::mech::{Body, BodyState, Loads, Motion, Pose, System};
use genu_core::mech::{EvalOptions, Workspace};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};

fn thesis_params() -> HertzParams {
    // 72 800 N/mm^2.5, e 2.5, C_max 966 N·s/mm, δ_max 0.01 mm
    HertzParams {
        k: 72800.0 * 1000f64.powf(2.5),
        e: 2.5,
        c_max: 966e3,
        d_max: 1e-5,
    }
}

/// A plane y = 0 sampled on a grid of `spacing` over ±6 mm, shifted by `offset`, against a
/// sphere of `radius` on a free body.
fn plane_sphere(spacing: f64, offset: Vec3, radius: f64) -> System {
    let n = (12e-3 / spacing).round() as usize + 1;
    let ground = Body {
        name: "plane".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    };
    let grid = HeightGrid::from_fn(
        (
            Vec3::new(-6e-3, 0.0, 6e-3) + offset,
            Vec3::x(),
            -Vec3::z(),
            Vec3::y(),
        ),
        (n, n),
        spacing,
        |_, _| 0.0,
    );
    let c = HertzContact::new(
        ContactPair {
            name: "c".into(),
            body_a: BodyId(0),
            body_b: BodyId(1),
        },
        grid,
        None,
        Target::Sphere {
            centre: Vec3::zeros(),
            radius,
        },
        Vec3::zeros(),
        thesis_params(),
        None,
    );
    System::new(
        vec![ground, free("ball", 4.0, 1e-3)],
        vec![Box::new(c)],
        vec![],
    )
}

fn states(depth: f64, radius: f64) -> Vec<BodyState> {
    vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose {
            r: Mat3::identity(),
            p: Vec3::new(0.0, radius - depth, 0.0),
        }),
    ]
}

fn force_at(sys: &System, depth: f64, radius: f64) -> f64 {
    let mut ws = Workspace::default();
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    sys.evaluate(
        &mut ws,
        &states(depth, radius),
        EvalOptions::DYNAMIC,
        &mut loads,
        &mut out,
    );
    out[0]
}

/// Offsets over a cell of spacing h, generic and symmetric ones.
fn offsets(h: f64) -> Vec<Vec3> {
    (0..5)
        .flat_map(|i| {
            (0..5).map(move |k| Vec3::new(i as f64 * h / 8.0 + 0.013 * h, 0.0, k as f64 * h / 8.0))
        })
        .collect()
}

#[test]
fn sphere_on_plane_gives_k_delta_e() {
    let r: f64 = 0.02;
    for depth_mm in [0.01, 0.05, 0.1] {
        let d: f64 = depth_mm * 1e-3;
        let exact = thesis_params().k * d.powf(2.5);
        // anywhere in a cell, on or between nodes: within the interpolation error
        let tol = if depth_mm < 0.02 { 1e-2 } else { 2e-3 };
        for o in offsets(1e-3).into_iter().chain([Vec3::zeros()]) {
            let f = force_at(&plane_sphere(1e-3, o, r), d, r);
            assert!(
                (f - exact).abs() / exact < tol,
                "{depth_mm} mm, offset {o:?}: {f} N vs {exact} N"
            );
        }
    }
}

#[test]
fn halving_the_grid_changes_the_force_by_less_than_one_percent() {
    // the sharpest curvature of the TKA pair (the 20 mm coronal radius, as if against a flat
    // insert) and a small penetration, where the relative error is largest
    let r: f64 = 0.02;
    let d: f64 = 0.01e-3;
    let exact = thesis_params().k * d.powf(2.5);
    let o = Vec3::new(0.373e-3, 0.0, 0.211e-3);
    let f1 = force_at(&plane_sphere(1e-3, o, r), d, r);
    let f05 = force_at(&plane_sphere(0.5e-3, o, r), d, r);
    assert!(
        (f1 - f05).abs() / f05 < 0.01,
        "1 → 0.5 mm changes F by {:.3}%",
        (f1 - f05).abs() / f05 * 100.0
    );
    let worst = |h: f64| {
        offsets(h)
            .into_iter()
            .map(|o| (force_at(&plane_sphere(h, o, r), d, r) - exact).abs() / exact)
            .fold(0.0, f64::max)
    };
    let (e2, e1, e05) = (worst(2e-3), worst(1e-3), worst(0.5e-3));
    eprintln!("worst relative force errors: 2 mm {e2:.2e}, 1 mm {e1:.2e}, 0.5 mm {e05:.2e}");
    assert!(
        e1 < e2 / 4.0 && e05 < e1 / 4.0,
        "worst errors {e2:.2e} {e1:.2e} {e05:.2e}"
    );
    assert!(e1 < 1e-2, "worst error at 1 mm {e1:.2e}");
}

#[test]
fn force_is_continuous_across_cells() {
    let mut ws = Workspace::default();
    let r: f64 = 0.02;
    let d: f64 = 0.05e-3;
    let exact = thesis_params().k * d.powf(2.5);
    let sys = plane_sphere(1e-3, Vec3::zeros(), r);
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    let mut prev: Option<f64> = None;
    // slide 3 mm in 1 µm steps along a diagonal, re-using the contact's warm start
    for i in 0..3000 {
        let x = i as f64 * 1e-6;
        let mut s = states(d, r);
        s[1].world_from_body.p += Vec3::new(x, 0.0, 0.37 * x);
        sys.evaluate(&mut ws, &s, EvalOptions::DYNAMIC, &mut loads, &mut out);
        assert!(
            (out[0] - exact).abs() / exact < 2e-3,
            "at {x:e} m: {} vs {exact}",
            out[0]
        );
        if let Some(p) = prev {
            assert!(
                (out[0] - p).abs() / exact < 1e-5,
                "jump at {x:e} m: {p} → {}",
                out[0]
            );
        }
        prev = Some(out[0]);
    }
}

#[test]
fn clearance_above_the_plane_is_the_gap() {
    let r: f64 = 0.02;
    let sys = plane_sphere(1e-3, Vec3::new(0.31e-3, 0.0, 0.17e-3), r);
    for gap in [1e-6, 1e-4, 2e-3] {
        let s = states(-gap, r);
        let c = sys
            .clearance(&mut Workspace::new(&sys), &s)
            .expect("the system has a contact");
        // close (nodes within 20 µm): the interpolated gap, within its error (≈ h⁴/R³, tens of
        // nm here); farther: the nearest node's, above the gap by at most h²/4R (12.5 µm)
        let tol = if gap < 2e-5 { 1e-7 } else { 1.25e-5 };
        assert!(
            c >= gap - 1e-7 && c - gap < tol,
            "gap {gap:e}: clearance {c:e}"
        );
        assert_eq!(force_at(&sys, -gap, r), 0.0);
    }
}

#[test]
fn dropped_body_settles_at_the_static_penetration() {
    let r: f64 = 0.02;
    let mut sys = plane_sphere(1e-3, Vec3::zeros(), r);
    let g = 9.81;
    sys.forces.push(Box::new(Gravity {
        g: Vec3::new(0.0, -g, 0.0),
    }));
    let sys = System::new(sys.bodies, sys.forces, vec![]);
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose {
            r: Mat3::identity(),
            p: Vec3::new(0.0, r + 0.2e-3, 0.0),
        }),
    ];
    let mut it = Integrator::new(&sys, 0.0, states, DynamicOptions::default());
    // C_max / (dF/dδ) ≈ 0.5 s: the heavy damping makes the approach a slow creep; 5 s is
    // ten time constants
    it.advance_to(&sys, 5.0, "drop").unwrap();
    let depth = r - it.states[1].world_from_body.p.y;
    let exact = (4.0 * g / thesis_params().k).powf(1.0 / 2.5);
    assert!(
        (depth - exact).abs() / exact < 1e-3,
        "settled at {depth:e} m, analytic {exact:e} m"
    );
    // millisecond steps, not microseconds, once in contact
    let mean_h = 5.0 / it.report.steps as f64;
    assert!(mean_h > 2e-4, "mean step {mean_h:e} s over {:?}", it.report);
    eprintln!(
        "settled δ = {:.4} µm (analytic {:.4}), {:?}",
        depth * 1e6,
        exact * 1e6,
        it.report
    );
}
