//! Elastic-foundation contact against Johnson (Contact Mechanics §9.2): a rigid sphere of
//! radius R pressed δ into a flat foundation of modulus k = (1−ν)E/((1+ν)(1−2ν)h) gives
//! p(r) = k (δ − r²/2R) for r ≤ √(2Rδ), peak p = k δ and total F = π k R δ². With 4 mm²
//! elements and a patch of ≥ 50 of them the discretised force must be within 2% and the
//! peak pressure within 5%, and both must converge as the elements shrink.

mod common;
use common::{free, grid};
use genu_core::force::contact_ef::{foundation_modulus, FoundationContact};
use genu_core::force::ContactPair;
use genu_core::geometry::target::Target;
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::BodyId;
use genu_core::mech::{Body, BodyState, Loads, Motion, Pose, System};
use genu_core::mech::{EvalOptions, Workspace};

fn run(spacing: f64, offset: Vec3) -> (f64, f64, f64) {
    let mut ws = Workspace::default();
    let (r, d) = (0.150, 0.3e-3);
    let k = foundation_modulus(648e6, 0.46, 0.010);
    let n = (14e-3 / spacing) as i32;
    let centres = grid(n, spacing, offset);
    let areas = vec![spacing * spacing; centres.len()];
    let c = FoundationContact::new(
        ContactPair {
            name: "ef".into(),
            body_a: BodyId(0),
            body_b: BodyId(1),
        },
        centres,
        areas,
        k,
        Target::Sphere {
            centre: Vec3::zeros(),
            radius: r,
        },
        Vec3::zeros(),
    );
    let plane = Body {
        name: "insert".into(),
        mass_kg: 0.0,
        inertia_kg_m2: Mat3::zeros(),
        motion: Motion::Fixed,
        dof: None,
    };
    let sys = System::new(
        vec![plane, free("sphere", 1.0, 1e-3)],
        vec![Box::new(c)],
        vec![],
    );
    let states = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState::at_rest(Pose {
            r: Mat3::identity(),
            p: Vec3::new(0.0, r - d, 0.0),
        }),
    ];
    let mut loads = Loads::new(sys.ndof, false);
    let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
    sys.evaluate(&mut ws, &states, EvalOptions::DYNAMIC, &mut loads, &mut out);
    let f_exact = std::f64::consts::PI * k * r * d * d;
    let p_exact = k * d;
    // force (relative error), peak pressure (relative error), elements in contact
    (
        (out[0] - f_exact) / f_exact,
        (out[1] * 1e6 - p_exact) / p_exact,
        out[6],
    )
}

#[test]
fn sphere_on_foundation_matches_johnson() {
    let (ef, ep, count) = run(2e-3, Vec3::zeros());
    assert!(count >= 50.0, "{count} elements in contact");
    assert!(ef.abs() < 0.02, "force error {:.2}%", ef * 100.0);
    assert!(ep.abs() < 0.05, "peak pressure error {:.2}%", ep * 100.0);
    // an off-centre grid (no element under the lowest point) still meets both bounds
    let (ef, ep, _) = run(2e-3, Vec3::new(0.7e-3, 0.0, 0.4e-3));
    assert!(
        ef.abs() < 0.02 && ep.abs() < 0.05,
        "off-centre: force {:.2}%, peak {:.2}%",
        ef * 100.0,
        ep * 100.0
    );
}

#[test]
fn foundation_converges_as_elements_shrink() {
    let off = Vec3::new(0.37e-3, 0.0, 0.61e-3);
    let errs: Vec<f64> = [2e-3, 1e-3, 0.5e-3]
        .iter()
        .map(|&s| run(s, off * (s / 2e-3)).0.abs())
        .collect();
    assert!(errs[2] < errs[0], "{errs:?}");
    assert!(errs[2] < 0.005, "{errs:?}");
}
