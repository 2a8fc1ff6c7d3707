//! A compound pendulum on an undriven revolute joint, integrated by the implicit BDF2
//! integrator: the period must match the analytic one, the energy must be conserved (no force
//! does work but gravity; BDF2's numerical dissipation at the chosen tolerance is small), and
//! the joint must not drift apart (index-3 enforcement at every step).

mod common;
use common::{compound_pendulum_period, pendulum, Crossings};
use genu_core::math::Vec3;
use genu_core::solve::dynamic::{DynamicOptions, Integrator};

#[test]
fn pendulum_period_energy_and_joint_drift() {
    let (m, l, ic, g) = (1.0, 0.5, 2e-3, 9.81);
    let theta0: f64 = 0.1;
    let (sys, states) = pendulum(m, l, ic, Vec3::new(0.0, -g, 0.0), theta0);
    let opts = DynamicOptions {
        atol_m: 1e-8,
        atol_rad: 1e-8,
        h_max: 2e-3,
        ..Default::default()
    };
    let mut it = Integrator::new(&sys, 0.0, states, opts);
    let e0 = it.kinetic_energy(&sys) + it.potential_energy();
    let mut crossings = Crossings::default();
    crossings.push(0.0, it.states[1].world_from_body.p.x);
    let mut worst_energy: f64 = 0.0;
    let mut worst_drift: f64 = 0.0;
    let dt = 1e-3;
    for k in 1..=10_000 {
        let t = k as f64 * dt;
        it.advance_to(&sys, t, "pendulum").unwrap();
        crossings.push(t, it.states[1].world_from_body.p.x);
        let e = it.kinetic_energy(&sys) + it.potential_energy();
        worst_energy = worst_energy.max((e - e0).abs() / (m * g * l * (1.0 - theta0.cos())));
        worst_drift = worst_drift.max(it.constraint_violation(&sys));
    }
    let ip = ic + m * l * l;
    let exact = compound_pendulum_period(ip, m, g, l, theta0);
    let (mean, periods) = crossings.mean_period();
    assert!(periods >= 6, "{periods} periods");
    assert!(
        (mean - exact).abs() / exact < 1e-4,
        "period {mean} s vs {exact} s"
    );
    // energy relative to the swing energy m g l (1 − cos θ0)
    assert!(worst_energy < 1e-4, "energy error {worst_energy}");
    assert!(worst_drift < 1e-12, "joint drift {worst_drift} m");
    eprintln!("period {mean:.6} s (exact {exact:.6}), energy error {worst_energy:.2e}, drift {worst_drift:.2e} m, {:?}", it.report);
}

/// A run that would take more steps than its budget stops with an error that says where it
/// got to, instead of running on: 200 steps of at most 2 ms do not reach 1000 s.
#[test]
fn a_run_past_its_step_budget_stops_and_says_where() {
    let (sys, states) = pendulum(1.0, 0.5, 2e-3, Vec3::new(0.0, -9.81, 0.0), 0.1);
    let opts = DynamicOptions {
        h_max: 2e-3,
        max_steps: 200,
        ..Default::default()
    };
    let mut it = Integrator::new(&sys, 0.0, states, opts);
    let e = it
        .advance_to(&sys, 1000.0, "pendulum")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("pendulum: did not converge at t = 0.3"),
        "{e}"
    );
    assert!(
        e.contains("200 integrator steps, the most a run may take, reached 0.3"),
        "{e}"
    );
    assert!(e.contains("s of 1000.000000 s"), "{e}");
    assert_eq!(it.report.steps + it.report.rejected, 200);
}
