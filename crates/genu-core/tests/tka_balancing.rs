//! The shipped TKA model (thesis case study 2) against the thesis's trends, in genu's
//! clinical convention (docs/validation.md maps the thesis's coronal labels):
//!
//! * the balanced model meets the calibration criterion (every bundle ≥ 1 N somewhere over
//!   5–110°, none above 50 N), the largest medial–lateral difference is below 67 N and the
//!   total contact at 5° is within 90–250 N (literature 90–180 N);
//! * a varus tray tightens the lateral side (LCL bundle forces and lateral contact up), a
//!   valgus tray the medial side (MCL forces and medial contact up);
//! * a thicker insert raises every bundle and contact force, and by more than a thinner one
//!   lowers them; more anterior slope raises the total contact force;
//! * results are deterministic and independent of what ran before.

mod common;
use genu_core::mech::{EvalOptions, Workspace};
use genu_core::model::{Model, Variation};
use genu_core::record::Record;
use genu_core::scenario::calibration::{max_forces, MAX_N, TAUT_N};
use genu_core::scenario::passive_flexion::{run, FlexionOptions, Solver};
use std::path::{Path, PathBuf};

fn model_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_balancing.toml")
}

/// The shipped model with an implant variation.
fn model(v: Variation) -> Model {
    let path = model_path();
    let text = std::fs::read_to_string(&path).unwrap();
    Model::from_str_with(&text, "tka_balancing.toml", path.parent().unwrap(), &v).unwrap()
}

/// A model's text with its contacts on the sampled geometry (the insert's 1 mm grid against
/// the component's mesh) instead of the built-in implant's closed form.
fn sampled(text: &str) -> String {
    common::with_geometry(text, "sampled")
}

/// The shipped model on the sampled geometry, with an implant variation.
fn sampled_model(v: Variation) -> Model {
    let path = model_path();
    let text = sampled(&std::fs::read_to_string(&path).unwrap());
    Model::from_str_with(&text, "tka_balancing.toml", path.parent().unwrap(), &v).unwrap()
}

fn flex(v: Variation) -> (Model, Record) {
    let model = model(v);
    let rec = run(
        &model,
        &FlexionOptions::from_model(&model, Solver::QuasiStatic),
    )
    .unwrap();
    (model, rec)
}

fn peak(r: &Record, col: &str) -> f64 {
    r.values(col).unwrap().into_iter().fold(0.0, f64::max)
}

const MCL: [&str; 3] = ["aMCL", "iMCL", "pMCL"];
const LCL: [&str; 3] = ["aLCL", "sLCL", "pLCL"];

#[test]
fn balanced_model_meets_the_calibration_criterion() {
    let (model, rec) = flex(Variation::default());
    assert_eq!(rec.rows.len(), 106);
    for (name, f) in max_forces(&model, &rec) {
        assert!(
            (TAUT_N..=MAX_N).contains(&f),
            "{name}: largest force {f:.1} N"
        );
    }
    let m = rec.values("medial_contact_N").unwrap();
    let l = rec.values("lateral_contact_N").unwrap();
    let diff = m
        .iter()
        .zip(&l)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(diff < 67.0, "largest medial–lateral difference {diff:.1} N");
    // checked against the literature (models.md: 90–180 N at extension; the issue allows up to
    // 250 N for genu's implant): the total contact at 5°
    let total5 = rec.values("total_contact_N").unwrap()[0];
    assert!(
        (90.0..=250.0).contains(&total5),
        "total contact at 5°: {total5:.1} N"
    );
    // every angle converged within the acceptance bounds, and nothing is non-finite
    for col in ["residual_force_N", "residual_torque_Nm"] {
        let worst = peak(&rec, col);
        assert!(
            worst < if col.ends_with("Nm") { 0.02 } else { 0.1 },
            "{col} {worst}"
        );
    }
    assert!(rec.rows.iter().flatten().flatten().all(|x| x.is_finite()));
    // the posterior bundles slacken with flexion, the anterior ones take over (Blankevoort)
    let at = |c: &str, deg: usize| rec.values(c).unwrap()[deg - 5];
    for b in ["pMCL", "pLCL"] {
        assert!(
            at(&format!("{b}_force_N"), 5) > 2.0 * at(&format!("{b}_force_N"), 60),
            "{b}"
        );
    }
    for b in ["aMCL", "aLCL"] {
        assert!(
            at(&format!("{b}_force_N"), 75) > at(&format!("{b}_force_N"), 5),
            "{b}"
        );
    }
}

#[test]
fn varus_tightens_the_lateral_side_and_valgus_the_medial() {
    let (_, base) = flex(Variation::default());
    let (_, varus) = flex(Variation {
        varus_deg: 4.0,
        ..Default::default()
    });
    let (_, valgus) = flex(Variation {
        varus_deg: -4.0,
        ..Default::default()
    });
    for b in LCL {
        let c = format!("{b}_force_N");
        assert!(
            peak(&varus, &c) > peak(&base, &c),
            "varus: {b} {} vs {}",
            peak(&varus, &c),
            peak(&base, &c)
        );
    }
    assert!(peak(&varus, "lateral_contact_N") > peak(&base, "lateral_contact_N"));
    for b in MCL {
        let c = format!("{b}_force_N");
        assert!(
            peak(&valgus, &c) > peak(&base, &c),
            "valgus: {b} {} vs {}",
            peak(&valgus, &c),
            peak(&base, &c)
        );
    }
    assert!(peak(&valgus, "medial_contact_N") > peak(&base, "medial_contact_N"));
}

#[test]
fn thickening_raises_everything_more_than_thinning_lowers_it() {
    let (_, base) = flex(Variation::default());
    let (_, thick) = flex(Variation {
        thickness_mm: 2.0,
        ..Default::default()
    });
    let (_, thin) = flex(Variation {
        thickness_mm: -2.0,
        ..Default::default()
    });
    let cols: Vec<String> = MCL
        .iter()
        .chain(&LCL)
        .map(|b| format!("{b}_force_N"))
        .chain([
            "medial_contact_N".into(),
            "lateral_contact_N".into(),
            "total_contact_N".into(),
        ])
        .collect();
    for c in &cols {
        let (b, up, down) = (peak(&base, c), peak(&thick, c), peak(&thin, c));
        assert!(up > b, "{c}: +2 mm {up:.1} vs {b:.1}");
        assert!(down < b, "{c}: −2 mm {down:.1} vs {b:.1}");
    }
    let (b, up, down) = (
        peak(&base, "total_contact_N"),
        peak(&thick, "total_contact_N"),
        peak(&thin, "total_contact_N"),
    );
    assert!(
        up - b > b - down,
        "total: +2 mm adds {:.1} N, −2 mm removes {:.1} N",
        up - b,
        b - down
    );
}

#[test]
fn more_anterior_slope_raises_the_total_contact_force() {
    let (_, base) = flex(Variation::default());
    let (_, anterior) = flex(Variation {
        slope_deg: -4.0,
        ..Default::default()
    });
    assert!(peak(&anterior, "total_contact_N") > peak(&base, "total_contact_N"));
}

#[test]
fn results_do_not_depend_on_what_ran_before() {
    let path = model_path();
    let text = std::fs::read_to_string(&path).unwrap();
    let model = Model::from_str(&text, "tka", path.parent().unwrap()).unwrap();
    let opts = FlexionOptions {
        end_deg: 30.0,
        ..FlexionOptions::from_model(&model, Solver::QuasiStatic)
    };
    let first = run(&model, &opts).unwrap();
    // another configuration in between, with the same model object
    let _ = run(
        &model,
        &FlexionOptions {
            end_deg: 60.0,
            step_deg: 2.0,
            ..opts
        },
    )
    .unwrap();
    let again = run(&model, &opts).unwrap();
    assert_eq!(first.to_csv(), again.to_csv());
    let other = Model::from_str(&text, "tka", path.parent().unwrap()).unwrap();
    assert_eq!(first.to_csv(), run(&other, &opts).unwrap().to_csv());
}

#[test]
fn every_corner_of_the_allowed_range_converges() {
    // ±6° tilts and ±3 mm thickness, the CLI's and the sliders' limits: from the assembly the
    // thicker or tilted insert must be placed without a millimetre-deep interference
    for varus in [-6.0, 6.0] {
        for slope in [-6.0, 6.0] {
            for thickness in [-3.0, 3.0] {
                let (_, rec) = flex(Variation {
                    varus_deg: varus,
                    slope_deg: slope,
                    thickness_mm: thickness,
                    ..Default::default()
                });
                assert_eq!(rec.rows.len(), 106, "{varus} {slope} {thickness}");
                let worst = rec
                    .values("residual_force_N")
                    .unwrap()
                    .into_iter()
                    .fold(0.0, f64::max);
                assert!(
                    worst < 0.1,
                    "{varus} {slope} {thickness}: residual {worst} N"
                );
            }
        }
    }
}

#[test]
fn every_row_carries_the_residual_of_its_own_loads() {
    // a 3° varus tray with 6° anterior slope and a thinner insert: at 102° the lateral
    // contact's interpolated depth held two nearby maxima (found at −3 mm, with the zero-load
    // lengths from the unsettled assembly pose), and the search's warm start after the line
    // search's trials found the other one when the converged pose was evaluated again for its
    // outputs — a row of 46.8 N lateral contact (7.7 N either side) carrying a 31 N residual.
    // The solver now goes on from such a re-evaluation. With today's zero-load lengths Newton
    // stalls at −3 mm (docs/validation.md), so the test runs the nearest insert it gets
    // through, −2.5 mm.
    let (_, rec) = flex(Variation {
        varus_deg: 3.0,
        slope_deg: -6.0,
        thickness_mm: -2.5,
        ..Default::default()
    });
    let residual = rec.values("residual_force_N").unwrap();
    let lateral = rec.values("lateral_contact_N").unwrap();
    let worst = residual.iter().copied().fold(0.0, f64::max);
    assert!(worst < 0.1, "largest residual {worst} N");
    // and the lateral contact changes smoothly from angle to angle there (≈ 0.1 N per degree)
    for k in 95..rec.rows.len() - 1 {
        assert!(
            (lateral[k + 1] - lateral[k]).abs() < 2.0,
            "row {k}: {} N then {} N",
            lateral[k],
            lateral[k + 1]
        );
    }
}

#[test]
fn a_stalled_run_keeps_the_angles_solved_before_the_stall() {
    // 6° anterior slope on coarse fan-closed condyles under the sampled Hertz law: Newton
    // stagnates at 108° (the foundation law, each element along its own interpolated normal,
    // converges on the same meshes)
    use genu_core::model::variants::{write_coarse_hertz, COARSE_HERTZ_STALL};
    let dir = std::env::temp_dir().join(format!("genu-stall-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = write_coarse_hertz(&dir).unwrap();
    let ([varus_deg, slope_deg, thickness_mm], at) = COARSE_HERTZ_STALL;
    let v = Variation {
        varus_deg,
        slope_deg,
        thickness_mm,
        ..Default::default()
    };
    let model = Model::from_str_with(
        &std::fs::read_to_string(&path).unwrap(),
        "coarse_hertz.toml",
        &dir,
        &v,
    );
    let _ = std::fs::remove_dir_all(&dir);
    let model = model.unwrap();
    let opts = FlexionOptions::from_model(&model, Solver::QuasiStatic);
    let p = genu_core::scenario::passive_flexion::run_with(&model, &opts, None, &());
    assert_eq!(p.failed_at_deg, Some(at));
    assert!(
        matches!(p.error, Some(genu_core::error::Error::Convergence { .. })),
        "{:?}",
        p.error
    );
    assert_eq!(p.record.rows.len(), 103);
    assert_eq!(p.stats.len(), 103);
    // the same rows, bit for bit, as a flexion that ends before the stall
    let before = run(
        &model,
        &FlexionOptions {
            end_deg: 107.0,
            ..opts
        },
    )
    .unwrap();
    let bits = |r: &Record| {
        r.rows
            .iter()
            .flatten()
            .map(|x| x.map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(&p.record), bits(&before));
}

#[test]
fn a_condyle_on_the_insert_flank_rides_its_rounded_edge_without_a_stall() {
    // 4° varus, 6° anterior slope, a 3 mm thinner insert: the medial compartment lifts off
    // and the lateral condyle alone rides up the lateral insert's flank to its articular
    // arc's edge (contact point beyond 31.5 mm from the midline). With the former sharp
    // edge (53° to the side wall) the contact force jumped there and Newton stalled at 78°;
    // over the rounded edge both solvers go through and agree (from 15° on, within 5 % or
    // 3 N on the lateral contact and the LCL bundles, the solver-agreement bound)
    let v = Variation {
        varus_deg: 4.0,
        slope_deg: -6.0,
        thickness_mm: -3.0,
        ..Default::default()
    };
    let (model, qs) = flex(v);
    assert_eq!(qs.rows.len(), 106);
    let ml = qs.values("lateral_ml_mm").unwrap();
    assert!(ml.iter().any(|z| *z < -31.5), "{ml:?}");
    assert!(qs
        .values("medial_contact_N")
        .unwrap()
        .iter()
        .all(|f| *f < 1.0));
    let dy = run(&model, &FlexionOptions::from_model(&model, Solver::Dynamic)).unwrap();
    for col in [
        "lateral_contact_N",
        "aLCL_force_N",
        "sLCL_force_N",
        "pLCL_force_N",
    ] {
        let (a, b) = (qs.values(col).unwrap(), dy.values(col).unwrap());
        for k in 10..a.len() {
            let d = (a[k] - b[k]).abs();
            assert!(
                d <= 3.0f64.max(0.05 * b[k].abs()),
                "{col} at {}°: {} N (quasi-static) vs {} N (dynamic)",
                5 + k,
                a[k],
                b[k]
            );
        }
    }
}

/// A one-piece insert (implant CAD ships the insert whole) sampled as two compartments with
/// `sampled_side` gives the shipped model's results, where each half is its own mesh: the same
/// triangles sampled, the same mass on the tibia (to rounding, summed in another order).
#[test]
fn a_one_piece_insert_split_by_plane_matches_the_two_halves() {
    use genu_core::model::builtin_mesh;
    let dir = std::env::temp_dir().join(format!("genu-one-piece-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut whole = builtin_mesh("insert_medial").unwrap();
    whole.append(&builtin_mesh("insert_lateral").unwrap());
    std::fs::write(
        dir.join("insert.obj"),
        whole.to_obj_mm("both insert halves"),
    )
    .unwrap();
    // an insert from a file is sampled, as are the halves it is compared with
    let shipped = sampled(&std::fs::read_to_string(model_path()).unwrap());
    // the two insert bodies become one, welded to the tray once; each contact samples its side
    // of the sagittal plane z = 0 (z is medial in this left knee's tibia frame)
    let (start, end) = (
        shipped.find("[[body]]\nname = \"insert_medial\"").unwrap(),
        shipped.find("[[body]]\nname = \"shank\"").unwrap(),
    );
    let block = &shipped[start..end];
    let one = block
        .replacen("name = \"insert_medial\"", "name = \"insert\"", 1)
        .replacen(
            "mesh = \"builtin:insert_medial\"",
            "mesh = \"insert.obj\"",
            1,
        );
    let one = &one[..one.find("[[body]]\nname = \"insert_lateral\"").unwrap()];
    let mut text = format!("{}{}{}", &shipped[..start], one, &shipped[end..]);
    let lateral_joint = text
        .find("[[joint]]\nname = \"lateral_insert_on_tray\"")
        .unwrap();
    let next = lateral_joint + text[lateral_joint + 1..].find("[[joint]]").unwrap() + 1;
    text.replace_range(lateral_joint..next, "");
    let text = text
        .replace("child = \"insert_medial\"", "child = \"insert\"")
        .replace("sampled = \"insert_medial\"", "sampled = \"insert\"\nsampled_side = { point_mm = [0.0, 0.0, 0.0], normal = [0.0, 0.0, 1.0] }")
        .replace("sampled = \"insert_lateral\"", "sampled = \"insert\"\nsampled_side = { point_mm = [0.0, 0.0, 0.0], normal = [0.0, 0.0, -1.0] }")
        .replace("inserts = [\"insert_medial\", \"insert_lateral\"]", "inserts = [\"insert\"]");
    assert!(
        !text.contains("insert_lateral") && !text.contains("insert_medial\""),
        "every reference to the halves replaced"
    );
    let split = Model::from_str(&text, "one_piece.toml", &dir).unwrap_or_else(|e| panic!("{e}"));
    let b = run(
        &split,
        &FlexionOptions::from_model(&split, Solver::QuasiStatic),
    )
    .unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let halves = sampled_model(Variation::default());
    let a = run(
        &halves,
        &FlexionOptions::from_model(&halves, Solver::QuasiStatic),
    )
    .unwrap();
    assert_eq!(a.rows.len(), b.rows.len());
    let mut cols: Vec<String> = MCL
        .iter()
        .chain(&LCL)
        .map(|n| format!("{n}_force_N"))
        .collect();
    cols.extend(["medial_contact_N", "lateral_contact_N"].map(String::from));
    for col in &cols {
        for (k, (x, y)) in a
            .values(col)
            .unwrap()
            .iter()
            .zip(b.values(col).unwrap())
            .enumerate()
        {
            // Newton stops each run within |Q| < 1e-3 N of its equilibrium, so the two agree
            // to about twice that (measured: 1.1e-3 N at most) unless a compartment sampled
            // other triangles (newtons)
            assert!(
                (x - y).abs() <= 2e-3,
                "{col} at row {k}: halves {x:.6} N, one piece {y:.6} N"
            );
        }
    }
}

/// At rest (no friction, no damping) every force of the shipped knee derives from its
/// potential energy: along lines through poses with both compartments in contact, 0.1 µm
/// (1e-8 rad) apart over ±1 µm (±1e-7 rad) in each of the tibia's six coordinates, the
/// energy's central differences are the generalised forces. A step of the energy — a contact
/// penetration jumping where a node's closest feature changes, as the smooth distance did at
/// creases and rims — fails this (it breaks the quasi-static solver's Newton steps), and so
/// does a force that is not the energy's gradient.
#[test]
fn forces_are_the_energys_gradient_along_lines_through_the_contact() {
    let mut ws = Workspace::default();
    use genu_core::mech::Loads;
    use nalgebra::DVector;
    for v in [
        Variation::default(),
        Variation {
            varus_deg: 4.0,
            slope_deg: 0.0,
            thickness_mm: 2.0,
            ..Default::default()
        },
    ] {
        let model = model(v);
        let sys = &model.system;
        let n = sys.ndof;
        let mut out = vec![0.0; *sys.output_offsets.last().unwrap()];
        let mut loads = Loads::new(n, false);
        let (medial, lateral) = (
            sys.output_offsets[sys.force_index("medial").unwrap()],
            sys.output_offsets[sys.force_index("lateral").unwrap()],
        );
        let mut checked = 0;
        for trial in 0..3 {
            // the assembled pose, moved by tens of micrometres (and into the insert)
            let mut dx = DVector::zeros(n);
            for i in 0..n {
                dx[i] = ((trial * 7 + i * 13) as f64).sin() * if i < 3 { 2e-5 } else { 2e-4 };
            }
            dx[1] += 2e-5;
            let base = sys.moved(&model.assembly, &dx);
            sys.evaluate(
                &mut ws,
                &base,
                EvalOptions::QUASI_STATIC,
                &mut loads,
                &mut out,
            );
            let (fm, fl) = (out[medial], out[lateral]);
            for j in 0..n {
                let h = if j < 3 { 1e-7 } else { 1e-8 };
                let line: Vec<(f64, f64)> = (-10..=10)
                    .map(|k| {
                        let mut e = DVector::zeros(n);
                        e[j] = k as f64 * h;
                        sys.evaluate(
                            &mut ws,
                            &sys.moved(&base, &e),
                            EvalOptions::QUASI_STATIC,
                            &mut loads,
                            &mut out,
                        );
                        (loads.energy, loads.q[j])
                    })
                    .collect();
                for k in 1..line.len() - 1 {
                    let slope = -(line[k + 1].0 - line[k - 1].0) / (2.0 * h);
                    let q = line[k].1;
                    // truncation ≈ h² F''/6 < 1e-4 N at these penetrations; rounding < 1e-7
                    assert!((slope - q).abs() < 1e-3 * (1.0 + q.abs()), "{v:?}, trial {trial} (medial {fm:.1} N, lateral {fl:.1} N), coordinate {j}, point {k}: −ΔE/Δx {slope:.6e} against Q {q:.6e}");
                    checked += 1;
                }
            }
            assert!(
                fm > 1.0 && fl > 1.0 || v != Variation::default(),
                "trial {trial}: medial {fm} N, lateral {fl} N"
            );
        }
        assert_eq!(checked, 3 * n * 19);
    }
}

/// Where a part of `model` is in the world at assembly.
fn world_from_part(model: &Model, name: &str) -> genu_core::mech::Pose {
    let p = model.part(name).unwrap();
    model.assembly[p.body]
        .world_from_body
        .compose(&p.body_from_part)
}

/// The femoral levers move the component by their stated motions (the femur frame is the
/// world: x anterior, y proximal, z medial for this left knee), and a right knee's external
/// rotation turns the other way in the world.
#[test]
fn femoral_levers_move_the_component_as_their_conventions_state() {
    use genu_core::math::Vec3;
    let base = world_from_part(&model(Variation::default()), "femoral_component");
    let moved = |v: Variation| world_from_part(&model(v), "femoral_component");
    // resections: pure shifts, to 1e-12 m
    let d = moved(Variation {
        distal_resection_mm: 2.0,
        posterior_resection_mm: -1.0,
        ..Default::default()
    });
    assert!((d.p - base.p - Vec3::new(-1e-3, 2e-3, 0.0)).norm() < 1e-12);
    assert!((d.r - base.r).norm() < 1e-12);
    // external rotation: the anterior flange turns laterally (−z), the posterior medial
    // condyle (x −20 mm, z +22 mm) moves anteriorly, by 3° about the long axis
    let r = moved(Variation {
        femoral_rotation_deg: 3.0,
        ..Default::default()
    });
    let anterior = r.r * base.r.transpose() * Vec3::x();
    assert!(anterior.z < 0.0 && (anterior.z + 3f64.to_radians().sin()).abs() < 1e-12);
    let medial_posterior = Vec3::new(-0.020, 0.0, 0.022);
    let at = r.apply(&base.inverse_apply(&medial_posterior));
    assert!(at.x > medial_posterior.x + 1e-3, "{at:?}");
    // flexion: the distal condyle (y −R) moves anteriorly, the anterior flange proximally
    let f = moved(Variation {
        femoral_flexion_deg: 3.0,
        ..Default::default()
    });
    let distal = Vec3::new(0.0, -0.025, 0.0);
    assert!(f.apply(&base.inverse_apply(&distal)).x > 1e-3);
    assert!((f.r * base.r.transpose() * Vec3::x()).y > 0.05);
    // a right knee: medial is −z, so external rotation turns the flange towards +z
    let path = model_path();
    let right = std::fs::read_to_string(&path)
        .unwrap()
        .replace("side = \"left\"", "side = \"right\"");
    let v = Variation {
        femoral_rotation_deg: 3.0,
        tibial_rotation_deg: 4.0,
        ..Default::default()
    };
    let m = Model::from_str_with(&right, "right.toml", path.parent().unwrap(), &v).unwrap();
    let r = world_from_part(&m, "femoral_component");
    assert!((r.r * base.r.transpose() * Vec3::x()).z > 0.05);
    // and the tray: external = the anterior edge towards lateral (+z on the right knee)
    let tray0 = world_from_part(&model(Variation::default()), "tibial_tray");
    let tray = world_from_part(&m, "tibial_tray");
    assert!((tray.r * tray0.r.transpose() * Vec3::x()).z > 0.05);
    let left = world_from_part(&model(v), "tibial_tray");
    assert!((left.r * tray0.r.transpose() * Vec3::x()).z < -0.05);
}

/// Femoral external rotation opens the medial flexion gap and tightens the lateral one
/// (the posterior medial condyle moves anteriorly): at 90° the medial compartment unloads and
/// the lateral one loads; internal rotation the reverse. In extension, on the distal
/// condyles, the effect is smaller.
#[test]
fn femoral_external_rotation_opens_the_medial_flexion_gap() {
    let (_, base) = flex(Variation::default());
    let rot = |deg| {
        flex(Variation {
            femoral_rotation_deg: deg,
            ..Default::default()
        })
        .1
    };
    let (ext, int) = (rot(3.0), rot(-3.0));
    let at = |r: &Record, c: &str, deg: usize| r.values(c).unwrap()[deg - 5];
    let (m, l) = ("medial_contact_N", "lateral_contact_N");
    assert!(at(&ext, m, 90) < at(&base, m, 90) - 10.0);
    assert!(at(&ext, l, 90) > at(&base, l, 90) + 10.0);
    assert!(at(&int, m, 90) > at(&base, m, 90) + 10.0);
    assert!(at(&int, l, 90) < at(&base, l, 90) - 10.0);
    let lcl = |r: &Record, deg| {
        LCL.iter()
            .map(|b| at(r, &format!("{b}_force_N"), deg))
            .sum::<f64>()
    };
    assert!(lcl(&ext, 90) > lcl(&base, 90), "the lateral side tightens");
    // the difference's change at 90° exceeds that at 5°
    let diff = |r: &Record, deg| at(r, m, deg) - at(r, l, deg);
    assert!(
        (diff(&ext, 90) - diff(&base, 90)).abs() > (diff(&ext, 5) - diff(&base, 5)).abs(),
        "{} {} {} {}",
        diff(&ext, 90),
        diff(&base, 90),
        diff(&ext, 5),
        diff(&base, 5)
    );
}

/// A distal resection loosens the extension gap (the total contact force at 5° more than
/// halves) and changes flexion by less than half as large a share; a posterior resection
/// loosens the flexion gap (at 90°) and changes extension by less than half as large a share
/// (the component moves 2 mm along the femur's axis, or along its anterior direction).
#[test]
fn distal_resection_loosens_extension_and_posterior_resection_flexion() {
    let total = |r: &Record, deg: usize| r.values("total_contact_N").unwrap()[deg - 5];
    let (_, base) = flex(Variation::default());
    let (_, distal) = flex(Variation {
        distal_resection_mm: 2.0,
        ..Default::default()
    });
    let (_, posterior) = flex(Variation {
        posterior_resection_mm: 2.0,
        ..Default::default()
    });
    // the share of the baseline's total that a lever removes at an angle
    let drop = |r: &Record, deg| 1.0 - total(r, deg) / total(&base, deg);
    assert!(drop(&distal, 5) > 0.5, "{}", drop(&distal, 5));
    assert!(drop(&distal, 5) > 2.0 * drop(&distal, 90).abs());
    assert!(drop(&posterior, 90) > 0.5, "{}", drop(&posterior, 90));
    // in extension the distal condyle moves 2 mm along the insert's dish too: a smaller share
    assert!(drop(&posterior, 90) > 2.0 * drop(&posterior, 5).abs());
}

/// A size up the catalogue tightens the knee at every angle (the femoral component and the
/// inserts 4 % larger: the condyles reach further into the same soft tissue), a size down
/// loosens it; the component's mesh is scaled by the sizes' ratio; a size beyond the catalogue
/// is refused with its range.
#[test]
fn a_larger_size_tightens_and_a_smaller_loosens() {
    let total = |r: &Record| r.values("total_contact_N").unwrap();
    let (base_model, base) = flex(Variation::default());
    let size = |s: f64| {
        flex(Variation {
            size_step: s,
            ..Default::default()
        })
    };
    let (up_model, up) = size(1.0);
    let (_, down) = size(-1.0);
    for ((b, u), d) in total(&base).iter().zip(total(&up)).zip(total(&down)) {
        assert!(u > *b && d < *b, "{d:.1} < {b:.1} < {u:.1}");
    }
    let extent = |m: &Model| {
        let mesh = m.part("femoral_component").unwrap().mesh.clone().unwrap();
        let (lo, hi) = mesh
            .vertices
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v.z), hi.max(v.z))
            });
        hi - lo
    };
    assert!((extent(&up_model) / extent(&base_model) - 1.04).abs() < 1e-12);
    let path = model_path();
    let text = std::fs::read_to_string(&path).unwrap();
    let e = Model::from_str_with(
        &text,
        "tka.toml",
        path.parent().unwrap(),
        &Variation {
            size_step: 4.0,
            ..Default::default()
        },
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("size steps -3 … +3"), "{e}");
}

/// With an insert catalogue the thickness lever takes only the catalogue's thicknesses, and a
/// value between them is refused naming them; auto-balance proposes a catalogue thickness.
#[test]
fn an_insert_catalogue_takes_only_its_thicknesses() {
    let path = model_path();
    let text = std::fs::read_to_string(&path).unwrap().replace(
        "size = 4\n",
        "size = 4\ninsert_thickness_mm = 10.0\ninsert_thicknesses_mm = [9.0, 10.0, 11.0, 12.5]\n",
    );
    let at = |t: f64| {
        Model::from_str_with(
            &text,
            "tka.toml",
            path.parent().unwrap(),
            &Variation {
                thickness_mm: t,
                ..Default::default()
            },
        )
    };
    at(2.5).unwrap();
    at(-1.0).unwrap();
    let e = at(0.5).err().unwrap().to_string();
    assert!(
        e.contains("+0.5 mm is not in the model's insert catalogue: its thicknesses are -1, +0, +1, +2.5 mm about its own 10 mm"),
        "{e}"
    );
    let start = genu_core::planning::Configuration::of(Variation {
        thickness_mm: 2.5,
        ..Default::default()
    });
    let p = genu_core::planning::balance::balance(
        &genu_core::planning::balance::Problem {
            text: &text,
            name: "tka.toml",
            base: path.parent().unwrap(),
            start: &start,
        },
        &genu_core::planning::balance::Settings {
            free: &genu_core::planning::balance::Free::parse_list("thickness").unwrap(),
            weights: Default::default(),
            max_evaluations: 60,
        },
    )
    .unwrap();
    let t = p.proposed.configuration.levers.thickness_mm;
    assert!([-1.0, 0.0, 1.0, 2.5].contains(&t), "{t}");
    assert!(
        t < 2.5,
        "the 12.5 mm insert overstuffs the balanced knee: {t}"
    );
}

/// The other knee is the mirror image: the shipped left knee run as a right knee gives the
/// same bundle and compartment forces (medial stays medial) to 1e-6 N at every angle, for the
/// balanced knee and under levers in the clinical convention (varus, femoral external
/// rotation, tibial external rotation: the same signs on both knees); its tibia is the mirror
/// image of the left one's.
#[test]
fn the_other_knee_is_the_mirror_image() {
    for v in [
        Variation::default(),
        Variation {
            varus_deg: 2.0,
            femoral_rotation_deg: 2.0,
            tibial_rotation_deg: 3.0,
            ..Default::default()
        },
    ] {
        let (left_model, left) = flex(v);
        let (right_model, right) = flex(Variation {
            other_side: true,
            ..v
        });
        assert_eq!(left_model.side, "left");
        assert_eq!(right_model.side, "right");
        assert_eq!(left.columns, right.columns);
        for c in left
            .columns
            .iter()
            .filter(|c| c.ends_with("_N") && !c.starts_with("residual"))
        {
            let (a, b) = (left.values(c).unwrap(), right.values(c).unwrap());
            let worst = a
                .iter()
                .zip(&b)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-6, "{c}: {worst:e} N apart ({})", v.describe());
        }
        let tibia = |m: &Model| m.assembly[m.part("tibia").unwrap().body].world_from_body.p;
        let (l, r) = (tibia(&left_model), tibia(&right_model));
        assert!(
            (l.x - r.x).abs() < 1e-12 && (l.y - r.y).abs() < 1e-12 && (l.z + r.z).abs() < 1e-12
        );
    }
}

/// The mesh contacts' model (file meshes, the elastic foundation) mirrored: its meshes are
/// mirrored (`mesh_mirror`), and the other knee's forces are the same to 1e-6 N.
#[test]
fn the_mesh_model_mirrors_with_its_meshes() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/models/tka_meshes.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let run = |other_side| {
        let m = Model::from_str_with(
            &text,
            "tka_meshes.toml",
            path.parent().unwrap(),
            &Variation {
                other_side,
                ..Default::default()
            },
        )
        .unwrap();
        let rec = run(&m, &FlexionOptions::from_model(&m, Solver::QuasiStatic)).unwrap();
        (m, rec)
    };
    let (lm, l) = run(false);
    let (rm, r) = run(true);
    let z = |m: &Model| {
        let mesh = m.part("femoral_component").unwrap().mesh.clone().unwrap();
        mesh.vertices.iter().map(|v| v.z).sum::<f64>()
    };
    assert!(
        (z(&lm) + z(&rm)).abs() < 1e-9,
        "the component's mesh is mirrored"
    );
    for c in [
        "medial_contact_N",
        "lateral_contact_N",
        "aMCL_force_N",
        "pLCL_force_N",
    ] {
        let (a, b) = (l.values(c).unwrap(), r.values(c).unwrap());
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "{c}: {worst:e} N apart");
    }
}
