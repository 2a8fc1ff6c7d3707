//! Hertz-type contact against analytic solutions.
//!
//! * A rigid sphere pressed δ into a sampled plane gives F = K δ^e exactly when a sample lies
//!   under the sphere's lowest point (the smooth maximum then equals that sample's depth to
//!   within τ·ln(1 + Σ exp(−dip/τ)), here < 1e-6 relative with τ = 0.05 µm).
//! * Off the grid, the sampled maximum under-estimates δ by the dip between samples; halving
//!   the spacing from the TKA insert's 0.25 mm must change F by less than 1% at its effective
//!   radius (≈ 120 mm) and a typical 50 µm penetration.
//! * A 4 kg body dropped on the contact with the thesis's stiff parameters settles, under the
//!   dynamic solver at millisecond-scale steps, at the static penetration (m g / K)^(1/e).

mod common;
use common::{free, grid};
use genu_core::force::contact_hertz::{HertzContact, HertzParams};
use genu_core::force::gravity::Gravity;
use genu_core::geometry::target::Target;
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::{Body, BodyState, Loads, Motion, Pose, System};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};

fn thesis_params() -> HertzParams {
    // 72 800 N/mm^2.5, e 2.5, C_max 966 N·s/mm, δ_max 0.01 mm
    HertzParams { k: 72800.0 * 1000f64.powf(2.5), e: 2.5, c_max: 966e3, d_max: 1e-5, tau: 0.05e-6 }
}

fn plane_sphere(spacing: f64, offset: Vec3, radius: f64) -> System {
    let n = (6e-3 / spacing) as i32;
    let ground = Body { name: "plane".into(), mass_kg: 0.0, inertia_kg_m2: Mat3::zeros(), motion: Motion::Fixed, dof: None };
    let c = HertzContact::new(
        "c".into(),
        0,
        grid(n, spacing, offset),
        1,
        Target::Sphere { centre: Vec3::zeros(), radius },
        Vec3::zeros(),
        thesis_params(),
        None,
    );
    System::new(vec![ground, free("ball", 4.0, 1e-3)], vec![Box::new(c)], vec![])
}

fn force_at(sys: &System, depth: f64, radius: f64) -> f64 {
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose { r: Mat3::identity(), p: Vec3::new(0.0, radius - depth, 0.0) }),
    ];
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    sys.evaluate(&states, &mut loads, &mut out);
    out[0]
}

#[test]
fn sphere_on_plane_gives_k_delta_e_exactly() {
    let r = 0.02;
    let sys = plane_sphere(0.5e-3, Vec3::zeros(), r);
    for depth_mm in [0.01, 0.05, 0.1] {
        let d = depth_mm * 1e-3;
        let f = force_at(&sys, d, r);
        let exact = thesis_params().k * d.powf(2.5);
        assert!((f - exact).abs() / exact < 1e-6, "{depth_mm} mm: {f} N vs {exact} N");
    }
}

#[test]
fn halving_the_sampling_changes_the_force_by_less_than_one_percent() {
    // effective radius of the TKA insert/condyle pair, 1/(1/R_f − 1/R_i) ≈ 120 mm; the
    // sphere's lowest point sits between samples (a generic offset)
    let r = 0.12;
    let d = 0.05e-3;
    let offset = Vec3::new(0.173e-3, 0.0, 0.211e-3);
    let f_coarse = force_at(&plane_sphere(0.25e-3, offset, r), d, r);
    let f_fine = force_at(&plane_sphere(0.125e-3, offset, r), d, r);
    let exact = thesis_params().k * d.powf(2.5);
    let change = (f_coarse - f_fine).abs() / f_fine;
    assert!(change < 0.01, "0.25 → 0.125 mm changes F by {:.2}%", change * 100.0);
    assert!((f_fine - exact).abs() / exact < 0.01, "{f_fine} vs {exact}");
    // and it converges: the worst error over offsets within a cell falls ≈ 4× per halving
    // until it meets the smooth maximum's own overshoot, ≤ τ ln(samples within ≈ τ of the
    // maximum) ≈ 0.1 µm here (0.5% of F)
    let worst = |h: f64| {
        (0..5)
            .flat_map(|i| (0..5).map(move |k| Vec3::new(i as f64 * h / 8.0, 0.0, k as f64 * h / 8.0)))
            .map(|o| (force_at(&plane_sphere(h, o, r), d, r) - exact).abs() / exact)
            .fold(0.0, f64::max)
    };
    let (e1, e2, e3) = (worst(0.5e-3), worst(0.25e-3), worst(0.125e-3));
    assert!(e2 < e1 / 3.0 && e3 <= e2 && e3 < 0.005, "worst errors {e1:.2e} {e2:.2e} {e3:.2e}");
    assert!(e2 < 0.01, "worst error at 0.25 mm {e2:.2e}");
}

#[test]
fn dropped_body_settles_at_the_static_penetration() {
    let r = 0.02;
    let mut sys = plane_sphere(0.5e-3, Vec3::zeros(), r);
    let g = 9.81;
    sys.forces.push(Box::new(Gravity { g: Vec3::new(0.0, -g, 0.0) }));
    let sys = System::new(sys.bodies, sys.forces, vec![]);
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose { r: Mat3::identity(), p: Vec3::new(0.0, r + 0.2e-3, 0.0) }),
    ];
    let mut it = Integrator::new(&sys, 0.0, states, DynamicOptions::default());
    // C_max / (dF/dδ) ≈ 0.5 s: the heavy damping makes the approach a slow creep; 5 s is
    // ten time constants
    it.advance_to(&sys, 5.0, "drop").unwrap();
    let depth = r - it.states[1].pose.p.y;
    let exact = (4.0 * g / thesis_params().k).powf(1.0 / 2.5);
    assert!((depth - exact).abs() / exact < 1e-3, "settled at {depth:e} m, analytic {exact:e} m");
    // millisecond steps, not microseconds, once in contact
    let mean_h = 5.0 / it.report.steps as f64;
    assert!(mean_h > 2e-4, "mean step {mean_h:e} s over {:?}", it.report);
    eprintln!("settled δ = {:.4} µm (analytic {:.4}), {:?}", depth * 1e6, exact * 1e6, it.report);
}
