//! The command line as a user meets it: outputs, metadata, refusals and their messages,
//! and bit-identical sweeps whatever the thread count.

mod common;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn genu(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(args)
        .output()
        .unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("genu-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// [`common::stall_model`] written into `dir`.
fn stall_model(dir: &Path) -> PathBuf {
    common::stall_model(dir)
}

/// [`common::STALL`] as flags, and its message.
const STALL: [&str; 3] = ["--varus=0", "--slope=-6", "--thickness=0"];
const STALL_AT: &str = "did not converge at driver 108.0°";

/// That the PNG at `path` matches `tests/snapshots/<name>.png`: the same size, and at most
/// 0.5 % of its pixels differing by more than 8 in a channel (the maps move by a pixel where a
/// solver's last digits do; a change of layout, scale or colours moves far more). With
/// `UPDATE_SNAPSHOTS` set, it replaces the reference instead.
fn png_snapshot(path: &Path, name: &str) {
    let reference =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("tests/snapshots/{name}.png"));
    if std::env::var_os("UPDATE_SNAPSHOTS").is_some() {
        std::fs::copy(path, &reference).unwrap();
        return;
    }
    let (a, b) = (
        image::open(path).unwrap().to_rgb8(),
        image::open(&reference)
            .unwrap_or_else(|e| {
                panic!("{}: {e} (UPDATE_SNAPSHOTS=1 draws it)", reference.display())
            })
            .to_rgb8(),
    );
    assert_eq!(a.dimensions(), b.dimensions(), "{name}: size");
    let differ = a
        .pixels()
        .zip(b.pixels())
        .filter(|(p, q)| p.0.iter().zip(q.0).any(|(x, y)| x.abs_diff(y) > 8))
        .count();
    let share = differ as f64 / (a.width() * a.height()) as f64;
    assert!(
        share <= 0.005,
        "{name}: {differ} pixels ({:.2} %) differ from the reference",
        100.0 * share
    );
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn simulate_writes_csv_and_metadata_and_refuses_to_overwrite() {
    let d = tmp("simulate");
    let out = d.join("run.csv");
    let o = genu(&["simulate", "--varus", "2", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "driver_deg",
        "flexion_deg",
        "aMCL_force_N",
        "aMCL_strain",
        "pLCL_force_N",
        "medial_contact_N",
        "lateral_contact_N",
        "total_contact_N",
        "medial_ap_mm",
        "medial_ml_mm",
        "lateral_ap_mm",
        "lateral_ml_mm",
        "tibia_varus_deg",
        "internal_rotation_deg",
        "anterior_mm",
        "medial_mm",
        "proximal_mm",
        "residual_force_N",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "missing column {col} in {header}"
        );
    }
    assert_eq!(csv.lines().count(), 1 + 106);
    assert!(!csv.contains("NaN") && !csv.contains("inf"));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["genu_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["run"]["variation"]["varus_deg"], 2.0);
    assert_eq!(meta["solver"]["kind"], "quasi-static");
    assert_eq!(meta["model"]["fnv1a64"].as_str().unwrap().len(), 16);
    // no silent overwrite
    let o = genu(&["simulate", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("exists; pass --force to replace it"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn out_of_range_and_bad_inputs_are_refused_clearly() {
    let d = tmp("refuse");
    let out = d.join("x.csv");
    let o = genu(&["simulate", "--varus", "7", "--out", out.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        stderr(&o)
            .contains("invalid parameter varus_deg: 7° is outside the supported range −6° … +6°"),
        "{}",
        stderr(&o)
    );
    let o = genu(&[
        "simulate",
        "--thickness=-3.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stderr(&o).contains("thickness_mm: -3.5 mm is outside the supported range −3 mm … +3 mm"),
        "{}",
        stderr(&o)
    );
    let o = genu(&[
        "simulate",
        "--model",
        "/no/such/model.toml",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stderr(&o).contains("cannot read the model file /no/such/model.toml"),
        "{}",
        stderr(&o)
    );
    for (range, says) in [
        ("1:-1:1", "--varus '1:-1:1': expected start:stop:step with the stop at or above the start (e.g. -4:4:2), got -1 below 1"),
        ("-4:4:0", "--varus '-4:4:0': expected start:stop:step with a positive step (e.g. -4:4:2), got a step of 0"),
        ("-4:4:-2", "got a step of -2"),
        ("-4:4", "--varus '-4:4': expected start:stop:step (e.g. -4:4:2) or a comma list (e.g. -2,0,2)"),
        ("1,nan", "--varus '1,nan': expected start:stop:step"),
        ("-4:inf:1", "--varus '-4:inf:1': expected start:stop:step"),
    ] {
        let o = genu(&["sweep", &format!("--varus={range}"), "--out", out.to_str().unwrap()]);
        assert!(!o.status.success() && stderr(&o).contains(says), "{range}: {}", stderr(&o));
    }
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[model]\nname = 3\n").unwrap();
    let o = genu(&[
        "simulate",
        "--model",
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stderr(&o)
            .contains("bad.toml:2:8: model.name: invalid type: integer `3`, expected a string"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn sweeps_are_bit_identical_whatever_the_thread_count() {
    let d = tmp("sweep");
    let (a, b) = (d.join("one.csv"), d.join("two.csv"));
    for (out, threads) in [(&a, "1"), (&b, "2")] {
        let o = genu(&[
            "sweep",
            "--full-factorial",
            "--varus=-2,2",
            "--thickness=0,1",
            "--threads",
            threads,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("4/4 configurations"), "{}", stderr(&o));
    }
    let (x, y) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert!(x == y, "sweeps differ between 1 and 2 threads");
    let text = String::from_utf8(x).unwrap();
    assert!(text.starts_with("varus_deg,slope_deg,thickness_mm,tibial_rotation_deg,femoral_rotation_deg,femoral_flexion_deg,distal_resection_mm,posterior_resection_mm,size_step,status,driver_deg,"));
    assert_eq!(text.lines().count(), 1 + 4 * 106);
    assert!(text
        .lines()
        .skip(1)
        .all(|l| l.split(',').nth(9) == Some("ok")));
    // and each configuration equals its own `genu simulate`
    let single = d.join("single.csv");
    assert!(genu(&[
        "simulate",
        "--varus=-2",
        "--thickness",
        "1",
        "--out",
        single.to_str().unwrap()
    ])
    .status
    .success());
    let single = std::fs::read_to_string(&single).unwrap();
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("-2,0,1,0,0,0,0,0,0,ok,"))
        .map(|l| &l["-2,0,1,0,0,0,0,0,0,ok,".len()..])
        .collect();
    assert_eq!(rows, single.lines().skip(1).collect::<Vec<_>>());
    std::fs::remove_dir_all(Path::new(&d)).unwrap();
}

#[test]
fn a_stalled_quasi_static_run_names_the_angle_writes_nothing_and_points_to_the_dynamic_solver() {
    // 6° anterior slope on the stalling model (coarse condyles under the Hertz law): Newton
    // stagnates at 108°; the dynamic solver gets through
    let d = tmp("stall");
    let out = d.join("run.csv");
    let model = stall_model(&d);
    let model = model.to_str().unwrap();
    let o = genu(
        &[
            &["simulate", "--model", model][..],
            &STALL,
            &["--out", out.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains(STALL_AT) && e.contains("--solver dynamic"),
        "{e}"
    );
    assert!(
        !out.exists() && !d.join("run.csv.json").exists(),
        "a failed run left files"
    );
    let o = genu(
        &[
            &["simulate", "--model", model][..],
            &STALL,
            &["--solver", "dynamic", "--out", out.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(&out).unwrap().lines().count(),
        1 + 106
    );
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn calibrate_reports_each_bundle_and_reproduces_the_shipped_model() {
    // the shipped model is `genu calibrate --reference-strain 0.03` of itself: every bundle at
    // 3 % strain in the settled pose at 5°, then no bundle above 50 N or never taut
    let d = tmp("calibrate");
    let out = d.join("tuned.toml");
    let o = genu(&[
        "calibrate",
        "--reference-strain",
        "0.03",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = String::from_utf8_lossy(&o.stdout);
    assert!(
        report.contains("l0_initial_mm")
            && report.contains("change_%")
            && report.contains("1 flexion run"),
        "{report}"
    );
    for b in ["aMCL", "iMCL", "pMCL", "aLCL", "sLCL", "pLCL"] {
        let row = report
            .lines()
            .find(|l| l.starts_with(b))
            .unwrap_or_else(|| panic!("no row for {b}: {report}"));
        assert_eq!(row.split_whitespace().nth(3), Some("0.0"), "{row}");
    }
    assert!(
        stderr(&o).contains("every bundle at strain 0.03 in the settled pose at 5°"),
        "{}",
        stderr(&o)
    );
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tka_balancing.toml"),
    )
    .unwrap();
    assert!(
        std::fs::read_to_string(&out).unwrap() == shipped,
        "the tuned file differs from the shipped model"
    );
    // an existing file is kept without --force; a strain out of range is refused
    let o = genu(&["calibrate", "--out", out.to_str().unwrap()]);
    assert!(
        !o.status.success() && stderr(&o).contains("--force"),
        "{}",
        stderr(&o)
    );
    let o = genu(&[
        "calibrate",
        "--reference-strain",
        "3",
        "--out",
        d.join("x.toml").to_str().unwrap(),
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("expected a value above 0 and below 0.5"),
        "{}",
        stderr(&o)
    );
    assert!(!d.join("x.toml").exists());
    // the dynamic solver calibrates too (for a model whose quasi-static solve stalls): the
    // shipped model meets the criterion under it as it stands, and the file says how it was made
    let dynamic = d.join("dynamic.toml");
    let o = genu(&[
        "calibrate",
        "--solver",
        "dynamic",
        "--out",
        dynamic.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("1 flexion run"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(std::fs::read_to_string(&dynamic)
        .unwrap()
        .contains("tuned by genu calibrate --solver dynamic (1 flexion run)"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_sweep_marks_a_failed_configuration_completes_the_others_and_exits_non_zero() {
    // on the stalling model 6° anterior slope stalls at 108° (quasi-static); the same slope
    // with 1° of varus converges. The issue: a
    // failed configuration is marked in its rows while the others complete, and the exit code
    // is non-zero
    let d = tmp("sweep-fail");
    let out = d.join("s.csv");
    let model = stall_model(&d);
    let o = genu(&[
        "sweep",
        "--model",
        model.to_str().unwrap(),
        "--full-factorial",
        "--varus=0,1",
        "--slope=-6",
        "--thickness=0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("1 of 2 configurations failed (marked in the status column)"),
        "{}",
        stderr(&o)
    );
    let text = std::fs::read_to_string(&out).unwrap();
    let ok = text
        .lines()
        .filter(|l| l.starts_with("1,-6,0,0,0,0,0,0,0,ok,"))
        .count();
    assert_eq!(ok, 106, "the converging configuration is complete");
    // the failed one keeps the angles solved before the failure (5–107°) and a row at 108° with
    // nothing but the angle, every one marked with the failure
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    assert!(
        text.lines().all(|l| l.split(',').count() == header.len()),
        "a line with the wrong number of cells"
    );
    let total = header.iter().position(|c| *c == "total_contact_N").unwrap();
    let failed: Vec<Vec<&str>> = text
        .lines()
        .filter(|l| l.starts_with("0,-6,0,0,0,0,0,0,0,"))
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(failed.len(), 103 + 1);
    for (k, cells) in failed.iter().enumerate() {
        assert!(
            cells[9].starts_with("failed: ") && cells[9].contains(STALL_AT),
            "{}",
            cells[9]
        );
        assert_eq!(cells[10], format!("{}", 5 + k), "driver_deg");
        if k < 103 {
            let f: f64 = cells[total].parse().unwrap();
            assert!(f.is_finite() && f >= 0.0, "{f}");
        } else {
            assert!(
                cells[11..].iter().all(|c| c.is_empty()),
                "the failing angle's row carries results"
            );
        }
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["run"]["failed"], 1);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn one_at_a_time_varies_each_factor_alone_from_the_balanced_knee() {
    let d = tmp("one-at-a-time");
    let out = d.join("o.csv");
    let o = genu(&[
        "sweep",
        "--one-at-a-time",
        "--varus=-4,4",
        "--thickness=2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    let mut configs: Vec<String> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(3).collect::<Vec<_>>().join(","))
        .collect();
    configs.dedup();
    configs.sort();
    // the balanced knee once, then each value with the other factors balanced
    assert_eq!(
        configs,
        ["-4,0,0", "0,0,0", "0,0,2", "4,0,0"],
        "{configs:?}"
    );
    assert_eq!(text.lines().count(), 1 + 4 * 106);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn plot_draws_the_validation_figures_and_their_numbers() {
    let d = tmp("plot");
    let o = genu(&["plot", "--out", d.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "fig29_balanced_bundles",
        "fig30_balanced_contacts",
        "fig31_varus_ligaments",
        "fig32_slope_ligaments",
        "fig33_thickness_ligaments",
        "fig34_contacts",
        "fig40_insert_sections",
        "planning_gaps",
        "planning_bands",
        "planning_tornado",
    ] {
        let png = std::fs::read(d.join(format!("{f}.png"))).unwrap();
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000,
            "{f}: {} bytes",
            png.len()
        );
    }
    let csv = std::fs::read_to_string(d.join("validation_numbers.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let balanced: Vec<&str> = csv
        .lines()
        .find(|l| l.starts_with("balanced,"))
        .unwrap()
        .split(',')
        .collect();
    let total5: f64 = balanced[col("total_at_5deg_N")].parse().unwrap();
    assert!((90.0..=250.0).contains(&total5), "{total5}");
    // the thesis's 16 curves: balanced in each family, ±2/±4° varus and slope, ±1/±2 mm
    assert_eq!(csv.lines().count(), 1 + 16);
    let _ = std::fs::remove_dir_all(&d);
}

/// A model without the thesis's bundles is refused before anything runs or is written,
/// with the names it lacks and what to use instead.
#[test]
fn plot_refuses_a_model_without_the_thesis_bundles() {
    let d = tmp("plot_other");
    std::fs::create_dir_all(&d).unwrap();
    let text = std::fs::read_to_string("assets/models/tka_balancing.toml")
        .unwrap()
        .replace("\"aMCL\"", "\"MCLa\"");
    let model = d.join("renamed.toml");
    std::fs::write(&model, text).unwrap();
    let out = d.join("figures");
    let o = genu(&[
        "plot",
        "--model",
        model.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("no force element named aMCL") && e.contains("genu simulate --model"),
        "{e}"
    );
    assert!(!out.exists(), "nothing written");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn help_gives_every_implant_flag_its_unit_range_and_sign() {
    for cmd in ["simulate", "sweep"] {
        let o = genu(&[cmd, "--help"]);
        assert!(o.status.success());
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        for needle in [
            "--varus",
            "deg, −6…6",
            "positive = varus",
            "valgus",
            "--slope",
            "positive = more posterior",
            "anterior",
            "--thickness",
            "mm, −3…3",
            "positive = thicker",
            "--tibial-rotation",
            "--femoral-rotation",
            "--femoral-flexion",
            "--distal-resection",
            "--posterior-resection",
            "positive = external",
            "positive = flexed",
            "positive = more bone resected",
            "--out",
            "--force",
        ] {
            assert!(
                text.contains(needle),
                "`genu {cmd} --help` lacks {needle:?}:\n{text}"
            );
        }
    }
}

#[test]
fn the_built_in_model_works_from_any_folder() {
    // the model and its meshes are embedded: run from a folder with no assets in it
    let d = tmp("elsewhere");
    let o = Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["simulate", "--varus", "1", "--out", "run.csv"])
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("run.csv"))
            .unwrap()
            .lines()
            .count(),
        1 + 106
    );
    assert!(!d.join("assets").exists());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn the_app_and_the_render_say_what_is_wrong_with_a_model_file_before_anything_opens() {
    let d = tmp("app-model");
    let bad = d.join("bad.toml");
    std::fs::write(&bad, "[model]\nname = \"x\"\nsided = \"left\"\n").unwrap();
    let png = d.join("app.png");
    for args in [
        vec!["app", "--model", bad.to_str().unwrap()],
        vec![
            "render",
            "--model",
            bad.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
    ] {
        let o = genu(&args);
        assert!(!o.status.success(), "{args:?}");
        let e = stderr(&o);
        assert!(
            e.contains(&format!(
                "{}:3:1: model.sided: unknown field `sided`",
                bad.display()
            )),
            "{args:?}: {e}"
        );
    }
    assert!(!png.exists());
    // a model that loads but has nothing to flex: refused before the app opens, said once
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tka_balancing.toml"),
    )
    .unwrap();
    let undriven: String = shipped
        .lines()
        .filter(|l| !l.starts_with("drive = "))
        .take_while(|l| *l != "[scenario]")
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(undriven.len() < shipped.len() && !undriven.contains("[scenario]"));
    let file = d.join("undriven.toml");
    std::fs::write(&file, undriven).unwrap();
    for args in [
        vec!["app", "--model", file.to_str().unwrap()],
        vec![
            "render",
            "--model",
            file.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
    ] {
        let o = genu(&args);
        assert!(!o.status.success(), "{args:?}");
        assert_eq!(stderr(&o).trim_end(), "genu: error: invalid parameter model: the model has no driven joint for a passive flexion", "{args:?}");
    }
    assert!(!png.exists());
    let o = genu(&["app", "--model", d.join("none.toml").to_str().unwrap()]);
    assert!(
        !o.status.success() && stderr(&o).contains("cannot read the model file"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `--solver auto`: the quasi-static solver, and the dynamic one where it stalls (on the
/// stalling model, 6° anterior slope: at 108°) — a complete run, the same rows as `--solver dynamic`,
/// and the sidecar says which solver ran and why; a sweep completes every configuration, exits
/// 0 and names the one the dynamic solver stood in for.
#[test]
fn solver_auto_lets_the_dynamic_solver_stand_in_where_the_quasi_static_one_stalls() {
    let d = tmp("auto");
    let model = stall_model(&d);
    let model = model.to_str().unwrap();
    let stall = [&["--model", model][..], &STALL].concat();
    let (auto, dynamic) = (d.join("auto.csv"), d.join("dynamic.csv"));
    let o = genu(
        &[
            &["simulate"][..],
            &stall,
            &["--solver", "auto", "--out", auto.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains(STALL_AT)
            && stderr(&o).contains("the dynamic solver stands in (--solver auto)"),
        "{}",
        stderr(&o)
    );
    let o = genu(
        &[
            &["simulate"][..],
            &stall,
            &["--solver", "dynamic", "--out", dynamic.to_str().unwrap()],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&auto).unwrap();
    assert_eq!(text.lines().count(), 1 + 106);
    assert_eq!(
        text,
        std::fs::read_to_string(&dynamic).unwrap(),
        "auto's rows are not the dynamic solver's"
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("auto.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["solver"]["kind"], "dynamic");
    assert_eq!(meta["run"]["solver_requested"], "auto");
    assert!(meta["run"]["quasi_static_failure"]
        .as_str()
        .unwrap()
        .contains(STALL_AT));
    // where the quasi-static solver converges, auto is the quasi-static run
    let (plain, qs) = (d.join("plain.csv"), d.join("qs.csv"));
    assert!(genu(&[
        "simulate",
        "--model",
        model,
        "--solver",
        "auto",
        "--out",
        plain.to_str().unwrap()
    ])
    .status
    .success());
    assert!(
        genu(&["simulate", "--model", model, "--out", qs.to_str().unwrap()])
            .status
            .success()
    );
    assert_eq!(
        std::fs::read_to_string(&plain).unwrap(),
        std::fs::read_to_string(&qs).unwrap()
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("plain.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["solver"]["kind"], "quasi-static");
    assert!(meta["run"]["quasi_static_failure"].is_null());
    // a sweep: both configurations complete, the stalled one by the dynamic solver
    let sweep = d.join("s.csv");
    let o = genu(&[
        "sweep",
        "--model",
        model,
        "--full-factorial",
        "--varus=0,1",
        "--slope=-6",
        "--thickness=0",
        "--solver",
        "auto",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("configuration slope -6°: the dynamic solver stood in"),
        "{}",
        stderr(&o)
    );
    let text = std::fs::read_to_string(&sweep).unwrap();
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("0,-6,0,0,0,0,0,0,0,ok,"))
        .map(|l| &l["0,-6,0,0,0,0,0,0,0,ok,".len()..])
        .collect();
    assert_eq!(
        rows,
        std::fs::read_to_string(&dynamic)
            .unwrap()
            .lines()
            .skip(1)
            .collect::<Vec<_>>()
    );
    assert_eq!(
        text.lines()
            .filter(|l| l.starts_with("1,-6,0,0,0,0,0,0,0,ok,"))
            .count(),
        106
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["run"]["failed"], 0);
    let standin = meta["run"]["dynamic_for"].as_array().unwrap();
    assert_eq!(standin.len(), 1);
    assert_eq!(standin[0]["variation"]["slope_deg"], -6.0);
    assert_eq!(standin[0]["variation"]["varus_deg"], 0.0);
    // and without auto, the failure's message says what auto would do
    let o = genu(&[
        "sweep",
        "--model",
        model,
        "--full-factorial",
        "--varus=0,1",
        "--slope=-6",
        "--thickness=0",
        "--out",
        d.join("q.csv").to_str().unwrap(),
    ]);
    assert!(
        !o.status.success()
            && stderr(&o).contains("--solver auto lets the dynamic solver stand in"),
        "{}",
        stderr(&o)
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// Without a graphics adapter (here: wgpu held to Vulkan, with no Vulkan driver to load) the
/// render says what is missing and which package provides it, writes nothing and exits 1:
/// no panic.
#[test]
fn render_without_a_graphics_adapter_names_the_missing_driver() {
    let dir = tmp("no-adapter");
    let out = dir.join("app.png");
    let o = Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["render", "--out"])
        .arg(&out)
        .env("WGPU_BACKEND", "vulkan")
        .env("VK_ICD_FILENAMES", dir.join("none.json"))
        .env("VK_DRIVER_FILES", dir.join("none.json"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.starts_with("genu: error: no graphics adapter found for the offscreen renderer")
            && e.contains("apt-get install mesa-vulkan-drivers"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    assert!(!out.exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The window on a display that is not there: an error line that says so and what to do
/// instead, no panic.
#[test]
fn the_app_without_its_display_says_so() {
    let o = Command::new(env!("CARGO_BIN_EXE_genu"))
        .arg("app")
        .env("DISPLAY", ":97")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("XDG_RUNTIME_DIR")
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.starts_with("genu: error: cannot open the display :97") && e.contains("genu render"),
        "{e}"
    );
    assert!(
        !e.contains("panicked") && !e.contains("XDG_RUNTIME_DIR"),
        "{e}"
    );
}

/// A sweep's worker threads are bounded before any is started: `--threads 100000` (which
/// started 10 002 threads) and `--threads 0` are refused with the range, nothing is written.
#[test]
fn a_sweep_refuses_a_thread_count_out_of_range() {
    let dir = tmp("threads");
    for n in ["100000", "0"] {
        let out = dir.join(format!("t{n}.csv"));
        let o = genu(&[
            "sweep",
            "--varus=2",
            "--threads",
            n,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
        let e = stderr(&o);
        assert!(
            e.starts_with(&format!(
                "genu: error: --threads {n}: expected 1 to 256 worker threads"
            )),
            "{e}"
        );
        assert!(!out.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `genu squat`: the built-in MP squat to 90° into a CSV (its columns, a row every 5 ms, the
/// last at 90°) and its sidecar (the scenario's settings); a passive-flexion model is refused
/// with what it lacks, and nothing is written.
#[test]
fn squat_writes_the_run_to_90_degrees_and_its_settings() {
    let d = tmp("squat");
    let out = d.join("mp.csv");
    let o = genu(&["squat", "--design", "mp", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("rows to 90."), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for c in [
        "time_s",
        "flexion_deg",
        "tf_force_filt_N",
        "vmed_N",
        "pf_force_N",
        "iPL_N",
    ] {
        assert!(header.contains(&c), "{c} in {header:?}");
    }
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let (t, f) = (0, 1);
    assert!((rows[1][t] - 0.005).abs() < 1e-12, "a row every 5 ms");
    let last = rows.last().unwrap();
    assert!((90.0..91.0).contains(&last[f]), "stops at {}°", last[f]);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("mp.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["scenario"]["kind"], "squat");
    assert_eq!(meta["scenario"]["stop_flexion_deg"], 90.0);
    assert_eq!(meta["model"]["name"], "squat_mp");
    // the hip followed its setpoint within 1.5 % of its travel: not flagged
    let pct = meta["tracking"]["percent_of_travel"].as_f64().unwrap();
    assert!(pct > 0.5 && pct < 2.0, "{pct} %");
    assert_eq!(meta["tracking"]["flagged"], false);
    // the rows at each degree beside it: 5° to 90°
    let deg = std::fs::read_to_string(d.join("mp_degrees.csv")).unwrap();
    assert_eq!(deg.lines().count(), 1 + 86);
    // the pressure maps beside it
    let pcsv = std::fs::read_to_string(d.join("mp_pressure.csv")).unwrap();
    assert!(pcsv.starts_with("flexion_deg,compartment,element,x_mm,z_mm,pressure_MPa\n"));
    assert!(pcsv.lines().count() > 1000, "{} rows", pcsv.lines().count());
    let png = std::fs::read(d.join("mp_pressure.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000);
    // the maps against their reference picture (UPDATE_SNAPSHOTS=1 redraws it)
    png_snapshot(&d.join("mp_pressure.png"), "squat_mp_pressure");
    // a model without a squat
    let bad = d.join("flex.csv");
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tka_balancing.toml");
    let o = genu(&[
        "squat",
        "--model",
        model.to_str().unwrap(),
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("has no squat ([scenario] kind = \"squat\")"),
        "{}",
        stderr(&o)
    );
    assert!(!bad.exists());
    // the quasi-static squat: its sidecar says so, the hip on its setpoint
    let qs = d.join("qs.csv");
    let o = genu(&[
        "squat",
        "--solver",
        "quasi-static",
        "--out",
        qs.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("qs.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["solver"]["kind"], "quasi-static");
    // and a squat model run as a passive flexion points to genu squat
    let sq = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/squat_uc.toml");
    let o = genu(&[
        "simulate",
        "--model",
        sq.to_str().unwrap(),
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("is a squat ([scenario] kind = \"squat\"), not a passive flexion: run it with `genu squat --model`"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu compare-squat`: both inserts' runs, the overlaid curves and the pressure maps on one
/// scale, every file there; each run's CSV the same bit for bit as `genu squat` writes alone
/// (the two run on two threads).
#[test]
fn compare_squat_writes_both_runs_and_the_figures() {
    let d = tmp("compare-squat");
    let o = genu(&["compare-squat", "--out", d.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["fig43_45_squat.png", "fig46_pressure.png"] {
        let png = std::fs::read(d.join(f)).unwrap();
        assert!(
            png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 20_000,
            "{f}"
        );
    }
    let alone = d.join("alone.csv");
    let o = genu(&["squat", "--design", "uc", "--out", alone.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(d.join("squat_uc.csv")).unwrap(),
        std::fs::read(&alone).unwrap()
    );
    assert!(
        std::fs::read_dir(&d).unwrap().all(|e| !e
            .unwrap()
            .file_name()
            .to_string_lossy()
            .starts_with('.')),
        "no temporaries left"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu doe`: a row a run in the factors' order, the least band power flagged best (and named
/// in the sidecar), a failed run marked with the others complete and the exit non-zero, a
/// factor the model lacks refused before any run, and nothing written then.
#[test]
fn doe_scores_each_run_and_flags_the_best() {
    let d = tmp("doe");
    let out = d.join("doe.csv");
    let o = genu(&[
        "doe",
        "--factor",
        "contact.pf.max_damping_ns_per_mm=20,180",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("genu doe: best run"), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "run,contact.pf.max_damping_ns_per_mm,band_power_N2,band_rms_N,flexion_end_deg,end_s,tf_force_N_end,max_error_mm,best,status"
    );
    assert_eq!(lines.len(), 3);
    let cells: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    assert_eq!((cells[0][1], cells[1][1]), ("20", "180"));
    let power: Vec<f64> = cells.iter().map(|c| c[2].parse().unwrap()).collect();
    let best = if power[0] <= power[1] { 0 } else { 1 };
    for (i, c) in cells.iter().enumerate() {
        assert_eq!(c[8], if i == best { "1" } else { "0" });
        assert_eq!(c[9], "ok");
        let rms: f64 = c[3].parse().unwrap();
        assert!((rms * rms - power[i]).abs() < 1e-9 * power[i]);
        assert!(c[4].parse::<f64>().unwrap() >= 90.0);
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("doe.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["best"]["run"], best as u64 + 1);
    assert_eq!(meta["scoring"]["band_hz"], serde_json::json!([5.0, 50.0]));
    // a run that fails (a patellar contact too soft to hold) is marked; the others complete
    let failing = d.join("failing.csv");
    let o = genu(&[
        "doe",
        "--factor",
        "contact.pf.stiffness_n_per_mm_e=1,30000",
        "--threads",
        "1",
        "--out",
        failing.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("1 of 2 runs failed"), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&failing).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(
        rows[0].starts_with("1,1,,,,,,,0,failed: squat (squat_uc)"),
        "{}",
        rows[0]
    );
    assert!(rows[1].ends_with(",1,ok"), "{}", rows[1]);
    // a factor the model does not have: refused before any run, nothing written
    let none = d.join("none.csv");
    let o = genu(&[
        "doe",
        "--factor",
        "contact.tf_middle.max_damping_ns_per_mm=1,2",
        "--out",
        none.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("no [[contact]] is named 'tf_middle'"),
        "{}",
        stderr(&o)
    );
    assert!(!none.exists() && !d.join("none.csv.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu tune-pid`: the tendon rule writes the model with the gains found (K_d = K_p·10⁻³ s,
/// K_i = 5) and a sidecar of every run, the last passing run's error under the bound; the
/// Ziegler–Nichols rule on the squat's damped loop is refused, with nothing written.
#[test]
fn tune_pid_writes_the_tuned_model_or_says_why_it_cannot() {
    let d = tmp("tune-pid");
    let out = d.join("tuned.toml");
    let o = genu(&[
        "tune-pid",
        "--percent",
        "1.5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(
        text.starts_with(
            "# controller 'quadriceps' tuned by genu tune-pid --rule tendon --percent 1.5: K_p "
        ),
        "{}",
        text.lines().next().unwrap()
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("tuned.toml.json")).unwrap()).unwrap();
    let kp = meta["gains"]["kp_n_per_mm"].as_f64().unwrap();
    assert!((meta["gains"]["kd_n_s_per_mm"].as_f64().unwrap() - kp * 1e-3).abs() < 1e-12);
    assert_eq!(meta["gains"]["ki_n_per_mm_s"], 5.0);
    let runs = meta["runs"].as_array().unwrap();
    let at = runs
        .iter()
        .find(|r| r["kp_n_per_mm"].as_f64() == Some(kp))
        .unwrap();
    assert!(at["error_percent_of_travel"].as_f64().unwrap() < 1.5 && at["holds"] == true);
    assert!(
        text.contains(&format!("kp_n_per_mm = {kp}")),
        "the gain in place"
    );
    // the tuned model runs as a squat
    let sq = d.join("sq.csv");
    let o = genu(&[
        "squat",
        "--model",
        out.to_str().unwrap(),
        "--out",
        sq.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let zn = d.join("zn.toml");
    let o = genu(&[
        "tune-pid",
        "--rule",
        "ziegler-nichols",
        "--hold-s",
        "0.3",
        "--out",
        zn.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("no sustained oscillation up to K_p")
            && stderr(&o).contains("use the tendon rule"),
        "{}",
        stderr(&o)
    );
    assert!(!zn.exists() && !d.join("zn.toml.json").exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// The squat's collaterals (thesis §3.3: "l0 tuned with the passive flexion of case study 2"):
/// `assets/models/squat_knee_uc.toml` is `genu calibrate --reference-strain 0.03` of itself,
/// every bundle taut somewhere and none above 50 N, and both squat models carry its zero-load
/// lengths, bundle for bundle.
#[test]
fn the_squat_knee_calibrates_to_itself_and_the_squats_use_its_lengths() {
    let d = tmp("squat-knee");
    let out = d.join("tuned.toml");
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models");
    let knee = models.join("squat_knee_uc.toml");
    let o = genu(&[
        "calibrate",
        "--model",
        knee.to_str().unwrap(),
        "--reference-strain",
        "0.03",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = String::from_utf8_lossy(&o.stdout);
    for b in ["aMCL", "iMCL", "pMCL", "aLCL", "pLCL"] {
        let row = report.lines().find(|l| l.starts_with(b)).unwrap();
        let max: f64 = row.split_whitespace().nth(4).unwrap().parse().unwrap();
        assert!((1.0..=50.0).contains(&max), "{row}");
    }
    let shipped = std::fs::read_to_string(&knee).unwrap();
    assert!(std::fs::read_to_string(&out).unwrap() == shipped);
    // each bundle's zero_load_length_mm line, by the name above it
    let lengths = |text: &str| -> Vec<(String, String)> {
        let mut name = String::new();
        let mut out = Vec::new();
        for l in text.lines() {
            if let Some(n) = l.strip_prefix("name = \"") {
                name = n.trim_end_matches('"').to_string();
            }
            if let Some(v) = l.strip_prefix("zero_load_length_mm = ") {
                out.push((
                    name.clone(),
                    v.split_whitespace().next().unwrap().to_string(),
                ));
            }
        }
        out
    };
    let want = lengths(&shipped);
    assert_eq!(want.len(), 5);
    for squat in ["squat_uc.toml", "squat_mp.toml"] {
        let got = lengths(&std::fs::read_to_string(models.join(squat)).unwrap());
        assert_eq!(got, want, "{squat}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu stress`: a row per angle and moment sign with the columns, the varus moment
/// opening the lateral side and the valgus one the medial; a bad angle list is refused with
/// nothing written.
#[test]
fn stress_writes_the_openings_per_angle_and_side() {
    let d = tmp("stress");
    let out = d.join("stress.csv");
    let o = genu(&["stress", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(
        lines[0],
        "flexion_deg,moment_Nm,opening_deg,medial_opening_mm,lateral_opening_mm"
    );
    assert_eq!(lines.len(), 1 + 8);
    for l in &lines[1..] {
        let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        let (m, deg, med, lat) = (v[1], v[2], v[3], v[4]);
        assert!([5.0, 30.0, 60.0, 90.0].contains(&v[0]));
        if m > 0.0 {
            assert!(deg > 0.0 && lat > 0.0 && med == 0.0, "{l}");
        } else {
            assert!(deg < 0.0 && med > 0.0 && lat == 0.0, "{l}");
        }
    }
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("stress.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["scenario"]["moment_Nm"], 10.0);
    let bad = d.join("bad.csv");
    let o = genu(&["stress", "--at", "5,x", "--out", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--at '5,x': expected a comma list of angles"),
        "{}",
        stderr(&o)
    );
    let o = genu(&["stress", "--at", "120", "--out", bad.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("120°: expected a driver angle of the model's flexion"),
        "{}",
        stderr(&o)
    );
    assert!(!bad.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu gaps`: a row per driver angle with the columns, no gap negative, the sidecar's
/// summary the rows' (flexion gap at 90°); an out-of-range distraction is refused, nothing
/// written.
#[test]
fn gaps_writes_each_compartments_gap_over_the_flexion() {
    let d = tmp("gaps");
    let out = d.join("gaps.csv");
    let o = genu(&[
        "gaps",
        "--distraction",
        "200",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "driver_deg,medial_gap_mm,lateral_gap_mm");
    assert_eq!(lines.len(), 1 + 106);
    let rows: Vec<Vec<f64>> = lines[1..]
        .iter()
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(rows.iter().all(|r| r[1] >= 0.0 && r[2] >= 0.0));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("gaps.csv.json")).unwrap()).unwrap();
    assert_eq!(meta["scenario"]["distraction_N_per_compartment"], 200.0);
    let r90 = rows.iter().find(|r| r[0] == 90.0).unwrap();
    assert_eq!(
        meta["summary"]["flexion_90_deg"]["medial_mm"]
            .as_f64()
            .unwrap(),
        r90[1]
    );
    assert!(
        stderr(&o).contains("flexion gap (90°): medial"),
        "{}",
        stderr(&o)
    );
    let bad = d.join("bad.csv");
    let o = genu(&[
        "gaps",
        "--distraction",
        "5000",
        "--out",
        bad.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("at most 1000 N a compartment"),
        "{}",
        stderr(&o)
    );
    assert!(!bad.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// The squat-tuning and planning commands' bad flags: each refused with what was expected and
/// nothing written, before any run (a negative number reaches genu's own check, not clap's).
#[test]
fn the_new_commands_refuse_bad_flags_clearly() {
    let d = tmp("bad-flags");
    let out = d.join("x.csv");
    let f = "contact.pf.max_damping_ns_per_mm=1";
    for (args, what) in [
        (
            vec!["doe", "--factor", f, "--segment", "2"],
            "--segment 2: expected 4 to 65536 samples",
        ),
        (
            vec!["doe", "--factor", f, "--threads", "0"],
            "--threads 0: expected 1 to 256",
        ),
        (
            vec!["doe", "--factor", f, "--from-s", "-1"],
            "--from-s -1: expected a time of 0 s or more",
        ),
        (
            vec!["doe", "--factor", f, "--band", "50:5"],
            "--band '50:5': expected LO:HI",
        ),
        (
            vec!["doe", "--factor", f, "--signal", "nothing_N"],
            "the squat has no column 'nothing_N'",
        ),
        (
            vec!["doe", "--factor", "contact.pf=1"],
            "expected a field after [[contact]] 'pf'",
        ),
        (
            vec!["tune-pid", "--percent", "-1"],
            "expected a positive share of the travel, got -1 %",
        ),
        (
            vec!["tune-pid", "--rule", "ziegler-nichols", "--hold-s", "100"],
            "expected a hold of 0 to 60 s",
        ),
        (
            vec!["stress", "--moment", "-5"],
            "expected a moment above 0 and at most 100 N·m, got -5",
        ),
        (
            vec!["stress", "--at", ","],
            "--at ',': expected a comma list of angles",
        ),
        (
            vec!["gaps", "--distraction", "nan"],
            "at most 1000 N a compartment, got NaN",
        ),
    ] {
        let mut a = args.clone();
        a.extend(["--out", out.to_str().unwrap()]);
        let o = genu(&a);
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(what), "{args:?}: {}", stderr(&o));
        assert!(
            !out.exists() && !d.join("x.csv.json").exists(),
            "{args:?} wrote"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu balance` undoes a 2° varus tray and writes a plan that `simulate --plan` runs to
/// the same numbers as the lever flags; an impossible range says which criteria bind and
/// writes nothing.
#[test]
fn balance_writes_a_plan_that_simulate_runs() {
    let d = tmp("balance");
    let plan = d.join("plan.toml");
    let o = genu(&[
        "balance",
        "--varus",
        "2",
        "--free",
        "varus",
        "--out",
        plan.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("FAILS clinical balance") && e.contains("meets clinical balance"),
        "{e}"
    );
    let text = std::fs::read_to_string(&plan).unwrap();
    assert!(text.contains("not a medical device"));
    let v: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("varus_deg = "))
        .unwrap()
        .parse()
        .unwrap();
    assert!((-0.5..=0.75).contains(&v), "proposed varus {v}");
    let (by_plan, by_flag) = (d.join("p.csv"), d.join("f.csv"));
    assert!(genu(&[
        "simulate",
        "--plan",
        plan.to_str().unwrap(),
        "--out",
        by_plan.to_str().unwrap()
    ])
    .status
    .success());
    let flag = format!("--varus={v}");
    assert!(
        genu(&["simulate", &flag, "--out", by_flag.to_str().unwrap()])
            .status
            .success()
    );
    assert_eq!(
        std::fs::read(&by_plan).unwrap(),
        std::fs::read(&by_flag).unwrap()
    );
    // a flag beside the plan overrides its lever
    let over = d.join("o.csv");
    assert!(genu(&[
        "simulate",
        "--plan",
        plan.to_str().unwrap(),
        "--varus",
        "2",
        "--out",
        over.to_str().unwrap()
    ])
    .status
    .success());
    assert_ne!(
        std::fs::read(&over).unwrap(),
        std::fs::read(&by_plan).unwrap()
    );
    // no plan in the range meets the criteria
    let none = d.join("none.toml");
    let o = genu(&[
        "balance",
        "--varus",
        "4",
        "--free",
        "varus=3:6",
        "--out",
        none.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("meets every criterion: the best fails")
            && e.contains("clinical balance (largest medial–lateral difference"),
        "{e}"
    );
    assert!(!none.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu bands`: the same seed gives the same CSV for 1 and 2 threads; the sidecar holds
/// the probabilities and the spreads; `--tornado` ranks the factors.
#[test]
fn bands_are_the_same_for_any_thread_count() {
    let d = tmp("bands");
    let run = |threads: &str, out: &Path| {
        let mut a = vec![
            "bands",
            "--samples",
            "30",
            "--seed",
            "5",
            "--threads",
            threads,
        ];
        let t = d.join(format!("t{threads}.csv"));
        let (o, t) = (
            out.to_str().unwrap().to_string(),
            t.to_str().unwrap().to_string(),
        );
        a.extend(["--out", &o, "--tornado", &t]);
        let r = genu(&a);
        assert!(r.status.success(), "{}", stderr(&r));
    };
    let (one, two) = (d.join("b1.csv"), d.join("b2.csv"));
    run("1", &one);
    run("2", &two);
    assert_eq!(std::fs::read(&one).unwrap(), std::fs::read(&two).unwrap());
    let csv = std::fs::read_to_string(&one).unwrap();
    assert!(csv.starts_with("driver_deg,medial_contact_N_nominal,medial_contact_N_p5,"));
    assert_eq!(csv.lines().count(), 1 + 106);
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("b1.csv.json")).unwrap()).unwrap();
    let p = meta["probabilities"]["clinical balance"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&p));
    assert_eq!(meta["scenario"]["seed"], 5);
    let tornado = std::fs::read_to_string(d.join("t1.csv")).unwrap();
    assert_eq!(tornado, std::fs::read_to_string(d.join("t2.csv")).unwrap());
    assert!(tornado.starts_with("factor,low_N,high_N,effect_N\n"));
    assert_eq!(tornado.lines().count(), 1 + 21);
    let _ = std::fs::remove_dir_all(&d);
}

/// A plan file with a mistake is refused at its file:line:col; a plan made on another model
/// is refused naming both; a bad release flag says what it expected. Nothing is written.
#[test]
fn bad_plans_and_releases_are_refused_clearly() {
    let d = tmp("bad-plan");
    let out = d.join("x.csv");
    let plan = d.join("p.toml");
    let hash = {
        // the built-in model's hash, as a plan of it records it
        let o = genu(&[
            "balance",
            "--free",
            "varus=-0.5:0.5",
            "--max-evaluations",
            "10",
            "--out",
            plan.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let t = std::fs::read_to_string(&plan).unwrap();
        t.lines()
            .find_map(|l| l.strip_prefix("model_fnv1a64 = "))
            .unwrap()
            .trim_matches('"')
            .to_string()
    };
    let head = format!("[plan]\nformat = 1\nmodel = \"m\"\nmodel_fnv1a64 = \"{hash}\"\n");
    for (body, what) in [
        (
            "[levers]\nslope_deg = 7\n",
            "p.toml:6:13: levers.slope_deg: 7° is outside the supported range −6° … +6°",
        ),
        (
            "[levers]\nslop_deg = 1\n",
            "p.toml:6:1: levers.slop_deg: unknown field `slop_deg`",
        ),
        (
            "[uncertainty]\nsamples = 0\n",
            "p.toml:6:11: uncertainty.samples: expected 1 to 100000 samples, found 0",
        ),
        (
            "[releases_pct]\nxMCL = 2\n",
            "no bundle 'xMCL'; its bundles: aMCL, iMCL, pMCL, aLCL, sLCL, pLCL",
        ),
    ] {
        std::fs::write(&plan, format!("{head}{body}")).unwrap();
        let o = genu(&[
            "simulate",
            "--plan",
            plan.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(!o.status.success(), "{body}");
        assert!(stderr(&o).contains(what), "{body}: {}", stderr(&o));
        assert!(!out.exists());
    }
    std::fs::write(&plan, head.replace(&hash, "0123456789abcdef")).unwrap();
    let o = genu(&[
        "gaps",
        "--plan",
        plan.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(stderr(&o).contains("the plan was made on model 'm' (hash 0123456789abcdef), not on '<built-in tka_balancing.toml>'"), "{}", stderr(&o));
    for bad in ["aMCL", "aMCL=x", "=3", "aMCL=11"] {
        let flag = format!("--release={bad}");
        let o = genu(&["stress", &flag, "--out", out.to_str().unwrap()]);
        assert!(
            !o.status.success() && stderr(&o).contains("--release"),
            "{bad}: {}",
            stderr(&o)
        );
    }
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `genu sweep --plan`: the configurations are the plan's levers plus the design's, its
/// releases carried; the plan's own configuration's rows are `simulate --plan`'s, bit for bit.
#[test]
fn a_sweep_about_a_plan_carries_its_levers_and_releases() {
    let d = tmp("sweep-plan");
    let plan = d.join("p.toml");
    let o = genu(&[
        "balance",
        "--release",
        "aMCL=2",
        "--free",
        "varus,release:aMCL",
        "--out",
        plan.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (sweep, single) = (d.join("s.csv"), d.join("one.csv"));
    let p = plan.to_str().unwrap();
    assert!(genu(&[
        "sweep",
        "--plan",
        p,
        "--varus=-1,0,1",
        "--out",
        sweep.to_str().unwrap()
    ])
    .status
    .success());
    assert!(
        genu(&["simulate", "--plan", p, "--out", single.to_str().unwrap()])
            .status
            .success()
    );
    let text = std::fs::read_to_string(&sweep).unwrap();
    let varus: f64 = std::fs::read_to_string(&plan)
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("varus_deg = "))
        .unwrap()
        .parse()
        .unwrap();
    let prefix = format!("{varus},");
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with(&prefix))
        .map(|l| &l[l.find(",ok,").unwrap() + 4..])
        .collect();
    let single = std::fs::read_to_string(&single).unwrap();
    assert_eq!(rows, single.lines().skip(1).collect::<Vec<_>>());
    let configs: std::collections::BTreeSet<&str> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(configs.len(), 3, "{configs:?}");
    let _ = std::fs::remove_dir_all(&d);
}
