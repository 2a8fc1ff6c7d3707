//! Criterion benchmarks of the simulation core: one full force + Jacobian evaluation of the
//! TKA implant contact, one ligament bundle, one dynamic step, a model build with an implant
//! variation (geometry cached, as in a sweep or the app), and the whole quasi-static (balanced
//! and 4° varus with a 2 mm thicker insert) and dynamic passive flexions, and the flexion on
//! the mesh contacts (sampled Hertz, elastic foundation). Medians and the machine go to
//! docs/performance.md.

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use genu_core::force::ligament::Ligament;
use genu_core::force::{Attachment, EvalContext, ForceElement};
use genu_core::math::{Mat3, Vec3};
use genu_core::mech::BodyId;
use genu_core::mech::{Body, BodyState, EvalOptions, Loads, Motion, Pose, Scratch, Workspace};
use genu_core::model::{Model, Variation};
use genu_core::scenario::passive_flexion::{self, FlexionOptions, Solver};
use genu_core::solve::dynamic::{DynamicOptions, Integrator};
use nalgebra::DVector;
use std::path::Path;

fn model() -> Model {
    Model::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml"),
    )
    .unwrap()
}

fn benches(c: &mut Criterion) {
    let model = model();
    let sys = &model.system;
    // the assembled pose pushed 60 µm into both insert halves: ≈ 90 N per compartment
    let mut dx = DVector::zeros(sys.ndof);
    dx[1] = 60e-6;
    let states = sys.moved(&model.assembly, &dx);
    let contacts: Vec<usize> = ["medial", "lateral"]
        .iter()
        .map(|n| sys.force_index(n).unwrap())
        .collect();
    let mut loads = Loads::new(sys.ndof, true);
    let mut out = vec![0.0; 16];
    let ctx = EvalContext::new(&sys.bodies, &states, EvalOptions::DYNAMIC);
    // the run's warm starts, kept from one evaluation to the next as a solver keeps them
    let mut workspace = Workspace::new(sys);
    c.bench_function("tka_contact_force_and_jacobian", |b| {
        b.iter(|| {
            loads.clear();
            for &i in &contacts {
                sys.forces[i].eval(&ctx, workspace.scratch(i), &mut loads, &mut out);
            }
            std::hint::black_box(&loads.k);
        })
    });

    // the same on the mesh contacts' model: each compartment an elastic foundation of 3 220
    // elements (the insert surface's triangles) against the fan-closed condyles' 4 348
    // triangles, pushed 60 µm in
    let meshes = Model::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_meshes.toml"),
    )
    .unwrap();
    let msys = &meshes.system;
    let mstates = msys.moved(&meshes.assembly, &dx);
    let mcontacts: Vec<usize> = ["medial", "lateral"]
        .iter()
        .map(|n| msys.force_index(n).unwrap())
        .collect();
    let mut mloads = Loads::new(msys.ndof, true);
    let mctx = EvalContext::new(&msys.bodies, &mstates, EvalOptions::QUASI_STATIC);
    let mut mworkspace = Workspace::new(msys);
    let mut mout = vec![0.0; 16];
    c.bench_function("foundation_contact_force_and_jacobian", |b| {
        b.iter(|| {
            mloads.clear();
            for &i in &mcontacts {
                msys.forces[i].eval(&mctx, mworkspace.scratch(i), &mut mloads, &mut mout);
            }
            std::hint::black_box(&mloads.k);
        })
    });

    let bodies = vec![
        Body {
            name: "a".into(),
            mass_kg: 1.0,
            inertia_kg_m2: Mat3::identity(),
            motion: Motion::Free,
            dof: Some(0),
        },
        Body {
            name: "b".into(),
            mass_kg: 1.0,
            inertia_kg_m2: Mat3::identity(),
            motion: Motion::Free,
            dof: Some(6),
        },
    ];
    let lstates = vec![
        BodyState::at_rest(Pose::identity()),
        BodyState {
            world_from_body: Pose {
                r: Mat3::identity(),
                p: Vec3::new(0.0, -0.1, 0.0),
            },
            v: Vec3::new(0.0, -0.01, 0.0),
            w: Vec3::zeros(),
        },
    ];
    let lig = Ligament {
        name: "aMCL".into(),
        k: 2750.0,
        l0: 0.09,
        eps_l: 0.03,
        damping: 500.0,
        eps_damp: 0.01,
        path: vec![
            Attachment {
                body: BodyId(0),
                local: Vec3::new(0.0, 0.0, 0.04),
            },
            Attachment {
                body: BodyId(1),
                local: Vec3::new(0.0, 0.0, 0.03),
            },
        ],
        wrap: None,
    };
    let lctx = EvalContext::new(&bodies, &lstates, EvalOptions::DYNAMIC);
    let mut lloads = Loads::new(12, true);
    c.bench_function("ligament_force_and_jacobian", |b| {
        b.iter(|| {
            lloads.clear();
            lig.eval(&lctx, &mut Scratch::default(), &mut lloads, &mut out);
            std::hint::black_box(&lloads.k);
        })
    });

    // one wrapped tendon's path with its Hessian: the cylinder's closed form and the
    // ellipsoid's shooting, cold and warm (P and Q 50 and 52 mm from the centre)
    {
        use genu_core::geometry::wrap::{WrapCylinder, WrapEllipsoid};
        let (p, q) = (
            Vec3::new(0.0, 0.05, 0.004),
            Vec3::new(0.045, -0.025, -0.006),
        );
        let cylinder = WrapCylinder {
            radius: 0.034,
            sense: -1.0,
        };
        let ellipsoid = WrapEllipsoid {
            semi_axes: Vec3::new(0.034, 0.03, 0.04),
        };
        assert!(cylinder.path(&p, &q).wraps() && ellipsoid.path(&p, &q).wraps());
        c.bench_function("wrap_path_cylinder", |b| {
            b.iter(|| std::hint::black_box(cylinder.path(&p, &q)))
        });
        c.bench_function("wrap_path_ellipsoid", |b| {
            b.iter(|| std::hint::black_box(ellipsoid.path(&p, &q)))
        });
        // warm: from the solution at Q 0.1 mm away (a solver's next evaluation)
        let mut last = genu_core::geometry::wrap::WrapHint::default();
        ellipsoid.path_from(&p, &(q + Vec3::new(1e-4, 0.0, 0.0)), &mut last);
        c.bench_function("wrap_path_ellipsoid_warm", |b| {
            b.iter(|| {
                let mut hint = last;
                std::hint::black_box(ellipsoid.path_from(&p, &q, &mut hint))
            })
        });
    }

    // closest point on the femoral component: genu's BVH, its walk from a hint, and parry
    {
        use parry3d_f64::query::PointQuery;
        let m = genu_core::geometry::implant::ImplantParams::default().femoral_component();
        let sdf = genu_core::geometry::query::MeshSdf::new(m.clone(), 30.0);
        let verts: Vec<parry3d_f64::math::Vector> = m
            .vertices
            .iter()
            .map(|v| parry3d_f64::math::Vector::new(v.x, v.y, v.z))
            .collect();
        let pm = parry3d_f64::shape::TriMesh::new(verts, m.faces.clone()).unwrap();
        // points 50 µm inside the medial condyle's distal surface, 0.25 mm apart
        let pts: Vec<Vec3> = (0..400)
            .map(|i| {
                let (x, z) = (
                    (i % 20) as f64 * 2.5e-4 - 2.5e-3,
                    0.022 + (i / 20) as f64 * 2.5e-4 - 2.5e-3,
                );
                let (_, q, _) = sdf.closest(&Vec3::new(x, -0.03, z), 1.0, None).unwrap();
                q + Vec3::new(0.0, 5e-5, 0.0)
            })
            .collect();
        let hints: Vec<u32> = pts
            .iter()
            .map(|p| sdf.closest(p, 1.0, None).unwrap().0)
            .collect();
        c.bench_function("closest_point_400_genu_bvh", |b| {
            b.iter(|| {
                pts.iter()
                    .map(|p| sdf.closest(p, 1e-3, None).map(|r| r.1.x).unwrap_or(0.0))
                    .sum::<f64>()
            })
        });
        c.bench_function("closest_point_400_genu_walk", |b| {
            b.iter(|| {
                pts.iter()
                    .zip(&hints)
                    .map(|(p, &h)| {
                        sdf.query_walk(p, 1e-3, h, true)
                            .map(|r| r.sd)
                            .unwrap_or(0.0)
                    })
                    .sum::<f64>()
            })
        });
        c.bench_function("closest_point_400_parry", |b| {
            b.iter(|| {
                pts.iter()
                    .map(|p| {
                        pm.project_local_point(parry3d_f64::math::Vector::new(p.x, p.y, p.z), false)
                            .point
                            .x
                    })
                    .sum::<f64>()
            })
        });
    }

    let mut group = c.benchmark_group("slow");
    group.sample_size(10);
    let start = Integrator::new(
        sys,
        0.0,
        states.clone(),
        DynamicOptions {
            h_initial: 1e-3,
            ..Default::default()
        },
    );
    group.bench_function("tka_dynamic_step_1ms", |b| {
        b.iter_batched(
            || {
                Integrator::new(
                    sys,
                    0.0,
                    start.states.clone(),
                    DynamicOptions {
                        h_initial: 1e-3,
                        h_max: 1e-3,
                        ..Default::default()
                    },
                )
            },
            |mut it| {
                let _ = it.advance_to(sys, 1e-3, "bench");
                it
            },
            BatchSize::SmallInput,
        )
    });
    let opts = FlexionOptions::from_model(&model, Solver::QuasiStatic);
    group.bench_function("tka_passive_flexion_quasi_static_5_110", |b| {
        b.iter(|| passive_flexion::run(&model, &opts).unwrap())
    });
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let base = path.parent().unwrap().to_path_buf();
    let varied = Variation {
        varus_deg: 4.0,
        slope_deg: 0.0,
        thickness_mm: 2.0,
        ..Default::default()
    };
    group.bench_function("tka_model_build_varus4_plus2mm", |b| {
        b.iter(|| Model::from_str_with(&text, "tka_balancing.toml", &base, &varied).unwrap())
    });
    let off = Model::from_str_with(&text, "tka_balancing.toml", &base, &varied).unwrap();
    let off_opts = FlexionOptions::from_model(&off, Solver::QuasiStatic);
    group.bench_function("tka_passive_flexion_quasi_static_varus4_plus2mm", |b| {
        b.iter(|| passive_flexion::run(&off, &off_opts).unwrap())
    });
    let dyn_opts = FlexionOptions::from_model(&model, Solver::Dynamic);
    group.bench_function("tka_passive_flexion_dynamic_10_5_s", |b| {
        b.iter(|| passive_flexion::run(&model, &dyn_opts).unwrap())
    });
    // the mesh contacts on the built-in implant's meshes: the sampled Hertz law (the insert's
    // 1 mm grid against the component's 35 832 triangles) and the elastic foundation (the
    // insert's faces as springs)
    let sampled = genu_core::model::variants::with_geometry(&text, "sampled").unwrap();
    let sampled = Model::from_str(&sampled, "tka_balancing.toml", &base).unwrap();
    let s_opts = FlexionOptions::from_model(&sampled, Solver::QuasiStatic);
    group.bench_function("tka_passive_flexion_sampled_5_110", |b| {
        b.iter(|| passive_flexion::run(&sampled, &s_opts).unwrap())
    });
    let s2_opts = FlexionOptions {
        threads: 2,
        ..s_opts
    };
    group.bench_function("tka_passive_flexion_sampled_5_110_two_threads", |b| {
        b.iter(|| passive_flexion::run(&sampled, &s2_opts).unwrap())
    });
    let foundation = genu_core::model::variants::on_foundation(&text).unwrap();
    let foundation = Model::from_str(&foundation, "tka_balancing.toml", &base).unwrap();
    let f_opts = FlexionOptions::from_model(&foundation, Solver::QuasiStatic);
    group.bench_function("tka_passive_flexion_foundation_5_110", |b| {
        b.iter(|| passive_flexion::run(&foundation, &f_opts).unwrap())
    });
    // the mesh contacts' model: fan-closed condyle meshes (4 348 triangles) on open insert
    // surfaces (3 220 foundation elements a half)
    let meshes_path = base.join("tka_meshes.toml");
    let meshes_text = std::fs::read_to_string(&meshes_path).unwrap();
    let meshes = Model::from_str(&meshes_text, "tka_meshes.toml", &base).unwrap();
    let m_opts = FlexionOptions::from_model(&meshes, Solver::QuasiStatic);
    group.bench_function("tka_meshes_passive_flexion_5_110", |b| {
        b.iter(|| passive_flexion::run(&meshes, &m_opts).unwrap())
    });
    // the same with a helper thread evaluating the medial compartment beside the lateral
    let m2_opts = FlexionOptions {
        threads: 2,
        ..m_opts
    };
    group.bench_function("tka_meshes_passive_flexion_5_110_two_threads", |b| {
        b.iter(|| passive_flexion::run(&meshes, &m2_opts).unwrap())
    });
    // the same with each element's depth the faceted mesh's distance (`distance = "flat"`)
    let flat_text = meshes_text.replace(
        "law = \"foundation\"",
        "law = \"foundation\"\ndistance = \"flat\"",
    );
    assert_ne!(flat_text, meshes_text);
    let flat = Model::from_str(&flat_text, "tka_meshes.toml", &base).unwrap();
    let f_opts = FlexionOptions::from_model(&flat, Solver::QuasiStatic);
    group.bench_function("tka_meshes_flat_passive_flexion_5_110", |b| {
        b.iter(|| passive_flexion::run(&flat, &f_opts).unwrap())
    });
    // the squat (UC insert): its two tibiofemoral foundations (600 elements of 4 mm² a
    // compartment against the condyles' closed form) with the Jacobian, at the assembly's
    // overlap (≈ 1 760 N), and the whole dynamic squat to 90°
    let squat_text = std::fs::read_to_string(base.join("squat_uc.toml")).unwrap();
    let squat = Model::from_str(&squat_text, "squat_uc.toml", &base).unwrap();
    let ssys = &squat.system;
    let tf: Vec<usize> = ["tf_medial", "tf_lateral"]
        .iter()
        .map(|n| ssys.force_index(n).unwrap())
        .collect();
    let sctx = EvalContext::new(&ssys.bodies, &squat.assembly, EvalOptions::DYNAMIC);
    let mut sloads = Loads::new(ssys.ndof, true);
    let mut sworkspace = Workspace::new(ssys);
    let mut sout = vec![0.0; 16];
    group.bench_function(
        "squat_tf_foundations_force_and_jacobian_1200_elements",
        |b| {
            b.iter(|| {
                sloads.clear();
                for &i in &tf {
                    ssys.forces[i].eval(&sctx, sworkspace.scratch(i), &mut sloads, &mut sout);
                }
                std::hint::black_box(&sloads.k);
            })
        },
    );
    let squat_opts = genu_core::scenario::squat::SquatOptions::from_model(&squat).unwrap();
    group.bench_function("squat_uc_dynamic_to_90", |b| {
        b.iter(|| {
            genu_core::scenario::squat::run(&squat, &squat_opts)
                .unwrap()
                .record
        })
    });
    let mp_text = std::fs::read_to_string(base.join("squat_mp.toml")).unwrap();
    let squat_mp = Model::from_str(&mp_text, "squat_mp.toml", &base).unwrap();
    let mp_opts = genu_core::scenario::squat::SquatOptions::from_model(&squat_mp).unwrap();
    group.bench_function("squat_mp_dynamic_to_90", |b| {
        b.iter(|| {
            genu_core::scenario::squat::run(&squat_mp, &mp_opts)
                .unwrap()
                .record
        })
    });
    let mut qs_opts = squat_opts.clone();
    qs_opts.solver = genu_core::scenario::squat::SquatSolver::QuasiStatic;
    group.bench_function("squat_uc_quasi_static_to_90", |b| {
        b.iter(|| {
            genu_core::scenario::squat::run(&squat, &qs_opts)
                .unwrap()
                .record
        })
    });
    // planning on the shipped model: auto-balance of three levers from a knee put off
    // balance (varus −1.5°, femoral rotation +1.5°), and 500 Monte Carlo samples on 2 threads
    let plan_start = genu_core::planning::Configuration::of(Variation {
        varus_deg: -1.5,
        femoral_rotation_deg: 1.5,
        ..Default::default()
    });
    let free = genu_core::planning::balance::Free::parse_list("varus,slope=-3:3,femoral-rotation")
        .unwrap();
    let problem = genu_core::planning::balance::Problem {
        text: &text,
        name: "tka_balancing.toml",
        base: std::path::Path::new("."),
        start: &plan_start,
    };
    group.bench_function("balance_three_levers", |b| {
        b.iter(|| {
            genu_core::planning::balance::balance(
                &problem,
                &genu_core::planning::balance::Settings {
                    free: &free,
                    weights: Default::default(),
                    max_evaluations: 400,
                },
            )
            .unwrap()
            .evaluations
        })
    });
    group.bench_function("bands_500_samples_2_threads", |b| {
        b.iter(|| {
            genu_core::planning::bands::run(
                &text,
                "tka_balancing.toml",
                std::path::Path::new("."),
                &Default::default(),
                &Default::default(),
                2,
                &genu_core::planning::bands::Quiet,
            )
            .unwrap()
            .failed
        })
    });
    group.finish();
}

criterion_group!(core, benches);
criterion_main!(core);
