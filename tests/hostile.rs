//! Hostile input and faults against the binary: an endless mesh file, a bug (an injected
//! panic) in a simulation and in a sweep's worker, interrupted writes' leftovers, and flags
//! beyond their budget. Each case: the exact message, the exit code, and nothing left that a
//! user could take for a result.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn genu(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_genu"));
    c.args(args);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("genu-hostile-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn listing(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// A panic inside a flexion (a bug, injected at 45°) ends in one report naming the command,
/// the run, its configuration and the angle, with exit code 70 — no Rust panic text, and no
/// output file.
#[test]
fn a_panic_in_a_simulation_is_reported_with_its_run_and_angle() {
    let d = tmp("panic-simulate");
    let out = d.join("run.csv");
    let o = genu(
        &["simulate", "--varus", "2", "--out", out.to_str().unwrap()],
        &[("GENU_TEST_PANIC", "at driver 45.0°")],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(70), "{e}");
    assert!(
        e.starts_with(
            "genu: internal error (a bug in genu, not in your input): injected fault (GENU_TEST_PANIC) at "
        ),
        "{e}"
    );
    assert!(
        e.contains("\n  in: passive flexion of 'tka_balancing' (quasi-static solver), varus 2°, at driver 45.0°\n"),
        "{e}"
    );
    assert!(e.contains("\n  while running: "), "{e}");
    assert!(e.contains(" simulate --varus 2 --out "), "{e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.lines().count(), 4, "{e}");
    assert!(listing(&d).is_empty(), "{:?}", listing(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A panic in one of a sweep's workers names that worker's configuration; the sweep writes
/// nothing.
#[test]
fn a_panic_in_a_sweep_worker_names_its_configuration() {
    let d = tmp("panic-sweep");
    let out = d.join("sweep.csv");
    let o = genu(
        &[
            "sweep",
            "--varus",
            "0,2,4",
            "--threads",
            "2",
            "--out",
            out.to_str().unwrap(),
        ],
        &[("GENU_TEST_PANIC", "varus 4°, at driver 30.0°")],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(70), "{e}");
    assert!(
        e.contains("internal error (a bug in genu, not in your input): injected fault"),
        "{e}"
    );
    assert!(
        e.contains("in: passive flexion of 'tka_balancing' (quasi-static solver), varus 4°, at driver 30.0°"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    assert!(listing(&d).is_empty(), "{:?}", listing(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A mesh path naming an endless file (`/dev/zero`) is read to the mesh budget and refused,
/// not read until memory runs out.
#[test]
#[cfg(unix)]
fn an_endless_mesh_file_is_refused_at_its_budget() {
    let d = tmp("endless");
    let model = d.join("m.toml");
    let shipped = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/models/tka_balancing.toml"),
    )
    .unwrap();
    let from = "mesh = \"builtin:femur\"";
    assert!(shipped.contains(from), "test setup");
    std::fs::write(&model, shipped.replacen(from, "mesh = \"/dev/zero\"", 1)).unwrap();
    let out = d.join("run.csv");
    let o = genu(
        &[
            "simulate",
            "--model",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[],
    );
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains(": body[0].mesh: /dev/zero: the mesh file is larger than 512.0 MiB; at most 512.0 MiB are read"),
        "{e}"
    );
    assert_eq!(listing(&d), ["m.toml"]);
    std::fs::remove_dir_all(&d).unwrap();
}

/// The temporaries an interrupted run left (of a process that is gone) are removed by the
/// next run writing the same output; the sidecar names its result's size and SHA-256.
#[test]
fn the_next_run_removes_an_interrupted_runs_leftovers() {
    let d = tmp("leftovers");
    // pid 4194305 is above Linux's largest
    for f in [".run.csv.tmp-4194305-0", ".run.csv.json.tmp-4194305-1"] {
        std::fs::write(d.join(f), b"half a result").unwrap();
    }
    let out = d.join("run.csv");
    let o = genu(&["simulate", "--out", out.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    if cfg!(target_os = "linux") {
        assert_eq!(listing(&d), ["run.csv", "run.csv.json"]);
    }
    let csv = std::fs::read(&out).unwrap();
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("run.csv.json")).unwrap()).unwrap();
    use sha2::Digest;
    let sha: String = sha2::Sha256::digest(&csv)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect();
    assert_eq!(meta["result"]["sha256"], sha.as_str());
    assert_eq!(meta["result"]["bytes"], csv.len());
    assert_eq!(meta["result"]["file"], "run.csv");
    std::fs::remove_dir_all(&d).unwrap();
}

/// A calibration's iteration count is bounded by the flag's stated range.
#[test]
fn calibrate_refuses_an_iteration_count_out_of_range() {
    for n in ["0", "100000"] {
        let o = genu(
            &[
                "calibrate",
                "--max-iterations",
                n,
                "--out",
                "/nonexistent/x.toml",
            ],
            &[],
        );
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(
            e.contains(&format!("invalid value '{n}' for '--max-iterations <MAX_ITERATIONS>': {n} is not in 1..=1000")),
            "{e}"
        );
    }
}
