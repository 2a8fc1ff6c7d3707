//! Runs the shipped TKA model's passive flexion and prints a summary (development aid).
//! Arguments: a model file (`*.toml`), `dynamic`, `varus D`, `slope D`, `thickness MM`,
//! `repeat N` (time N runs after loading, for profiling); environment: `GENU_ALL` prints every
//! row, `GENU_STATS` the Newton iterations per angle.
use genu_core::model::Model;
use genu_core::scenario::passive_flexion::{run, run_with, FlexionOptions, Solver};
use std::path::Path;

fn main() {
    let path = std::env::args()
        .nth(1)
        .filter(|a| a.ends_with(".toml"))
        .unwrap_or("assets/models/tka_balancing.toml".into());
    let solver = if std::env::args().any(|a| a == "dynamic") {
        Solver::Dynamic
    } else {
        Solver::QuasiStatic
    };
    let t = std::time::Instant::now();
    // `varus D`, `slope D`, `thickness MM`: an implant variation
    let arg = |k: &str| {
        let a: Vec<String> = std::env::args().collect();
        a.iter()
            .position(|x| x == k)
            .and_then(|i| a.get(i + 1))
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    let v = genu_core::model::Variation {
        varus_deg: arg("varus"),
        slope_deg: arg("slope"),
        thickness_mm: arg("thickness"),
        ..Default::default()
    };
    let text = std::fs::read_to_string(&path).unwrap();
    let p = Path::new(&path);
    let model = Model::from_str_with(&text, &path, p.parent().unwrap(), &v).unwrap();
    eprintln!("load {:?}", t.elapsed());
    let mut opts = FlexionOptions::from_model(&model, solver);
    // `atol M`: the dynamic solver's position tolerance (m; rotation 10× in rad)
    if let Some(a) = Some(arg("atol")).filter(|a| *a > 0.0) {
        opts.dynamic_options.atol_m = a;
        opts.dynamic_options.atol_rad = 10.0 * a;
    }
    // `threads N`: the run's threads (a helper thread for the mesh contacts with 2)
    if let Some(n) = Some(arg("threads")).filter(|n| *n >= 1.0) {
        opts.threads = n as usize;
    }
    // `repeat N`: run N more times first (for profiling the solve without the load)
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "repeat") {
        let n: usize = args.get(i + 1).and_then(|v| v.parse().ok()).unwrap_or(20);
        let t = std::time::Instant::now();
        for _ in 0..n {
            run(&model, &opts).unwrap();
        }
        eprintln!("{n} runs: {:?} each", t.elapsed() / n as u32);
    }
    let t = std::time::Instant::now();
    let flexion = run_with(&model, &opts, None, &());
    let stats = flexion.stats.clone();
    match flexion.into_record() {
        Ok(rec) => {
            eprintln!(
                "run {:?}; iterations {}, evaluations {}",
                t.elapsed(),
                stats.iter().map(|s| s.iterations).sum::<usize>(),
                stats.iter().map(|s| s.evaluations).sum::<usize>()
            );
            if std::env::var_os("GENU_STATS").is_some() {
                eprintln!(
                    "iterations per angle: {:?}",
                    stats.iter().map(|s| s.iterations).collect::<Vec<_>>()
                );
                eprintln!(
                    "evaluations per angle: {:?}",
                    stats.iter().map(|s| s.evaluations).collect::<Vec<_>>()
                );
            }
            // the thesis's bundles where the model has them (a CAD model names its strands otherwise)
            let cols: Vec<&str> = [
                "driver_deg",
                "flexion_deg",
                "aMCL_force_N",
                "iMCL_force_N",
                "pMCL_force_N",
                "aLCL_force_N",
                "sLCL_force_N",
                "pLCL_force_N",
                "medial_contact_N",
                "lateral_contact_N",
                "tibia_varus_deg",
                "internal_rotation_deg",
                "anterior_mm",
            ]
            .into_iter()
            .filter(|c| rec.index(c).is_some())
            .collect();
            if std::env::var_os("GENU_BITS").is_some() {
                // every value of every row, as bits (FNV-1a): equal runs print equal hashes
                let mut h: u64 = 0xcbf29ce484222325;
                for r in &rec.rows {
                    for v in r.iter() {
                        h = (h ^ v.map_or(u64::MAX, f64::to_bits)).wrapping_mul(0x100000001b3);
                    }
                }
                eprintln!("bits {h:016x}");
            }
            println!("{}", cols.join("\t"));
            for r in rec
                .rows
                .iter()
                .step_by(if std::env::var_os("GENU_ALL").is_some() {
                    1
                } else {
                    5
                })
            {
                let v: Vec<String> = cols
                    .iter()
                    .map(|c| format!("{:.2}", r[rec.index(c).unwrap()].unwrap_or(f64::NAN)))
                    .collect();
                println!("{}", v.join("\t"));
            }
        }
        Err(e) => eprintln!("error after {:?}: {e}", t.elapsed()),
    }
}
