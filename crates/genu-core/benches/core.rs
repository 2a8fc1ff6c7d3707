//! Criterion benchmarks of the simulation core: one full force + Jacobian evaluation of the
//! TKA implant contact, one ligament bundle, one dynamic step, and the whole quasi-static
//! passive flexion. Medians and the machine go to docs/performance.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use genu_core::force::ligament::Ligament;
use genu_core::force::{Attachment, EvalContext, ForceElement};
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::{Body, BodyState, Loads, Motion, Pose};
use genu_core::model::Model;
use genu_core::scenario::passive_flexion::{self, FlexionOptions, Solver};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};
use nalgebra::DVector;
use std::path::Path;

fn model() -> Model {
    Model::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml")).unwrap()
}

fn benches(c: &mut Criterion) {
    let model = model();
    let sys = &model.system;
    // the assembled pose pushed 60 µm into both insert halves: ≈ 90 N per compartment
    let mut dx = DVector::zeros(sys.ndof);
    dx[1] = 60e-6;
    let states = sys.moved(&model.assembly, &dx);
    let contacts: Vec<usize> = ["medial", "lateral"].iter().map(|n| sys.force_index(n).unwrap()).collect();
    let mut loads = Loads::new(sys.ndof, true);
    let mut out = vec![0.0; 16];
    let ctx = EvalContext { bodies: &sys.bodies, states: &states, damping: true, stiction: true };
    c.bench_function("tka_contact_force_and_jacobian", |b| {
        b.iter(|| {
            loads.clear();
            for &i in &contacts {
                sys.forces[i].eval(&ctx, &mut loads, &mut out);
            }
            std::hint::black_box(&loads.k);
        })
    });

    let bodies = vec![
        Body { name: "a".into(), mass_kg: 1.0, inertia_kg_m2: Mat3::identity(), motion: Motion::Free, dof: Some(0) },
        Body { name: "b".into(), mass_kg: 1.0, inertia_kg_m2: Mat3::identity(), motion: Motion::Free, dof: Some(6) },
    ];
    let lstates = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState { pose: Pose { r: Mat3::identity(), p: Vec3::new(0.0, -0.1, 0.0) }, v: Vec3::new(0.0, -0.01, 0.0), w: Vec3::zeros() },
    ];
    let lig = Ligament {
        name: "aMCL".into(), k: 2750.0, l0: 0.09, eps_l: 0.03, damping: 500.0, eps_damp: 0.01,
        path: vec![Attachment { body: 0, local: Vec3::new(0.0, 0.0, 0.04) }, Attachment { body: 1, local: Vec3::new(0.0, 0.0, 0.03) }],
    };
    let lctx = EvalContext { bodies: &bodies, states: &lstates, damping: true, stiction: true };
    let mut lloads = Loads::new(12, true);
    c.bench_function("ligament_force_and_jacobian", |b| {
        b.iter(|| {
            lloads.clear();
            lig.eval(&lctx, &mut lloads, &mut out);
            std::hint::black_box(&lloads.k);
        })
    });

    let mut group = c.benchmark_group("slow");
    group.sample_size(10);
    let start = Integrator::new(sys, 0.0, states.clone(), DynamicOptions { h_initial: 1e-3, ..Default::default() });
    group.bench_function("tka_dynamic_step_1ms", |b| {
        b.iter_batched(
            || Integrator::new(sys, 0.0, start.states.clone(), DynamicOptions { h_initial: 1e-3, h_max: 1e-3, ..Default::default() }),
            |mut it| {
                let _ = it.advance_to(sys, 1e-3, "bench");
                it
            },
            BatchSize::SmallInput,
        )
    });
    let opts = FlexionOptions::from_model(&model, Solver::QuasiStatic);
    group.bench_function("tka_passive_flexion_quasi_static_5_110", |b| b.iter(|| passive_flexion::run(&model, &opts).unwrap()));
    group.finish();
}

criterion_group!(core, benches);
criterion_main!(core);
