//! Runs the shipped TKA model's passive flexion and prints a summary (development aid).
use genu_core::model::Model;
use genu_core::scenario::passive_flexion::{run_with_stats, FlexionOptions, Solver};
use std::path::Path;

fn main() {
    let path = std::env::args().nth(1).unwrap_or("assets/models/tka_balancing.toml".into());
    let solver = if std::env::args().any(|a| a == "dynamic") { Solver::Dynamic } else { Solver::QuasiStatic };
    let t = std::time::Instant::now();
    let model = Model::load(Path::new(&path)).unwrap();
    eprintln!("load {:?}", t.elapsed());
    let t = std::time::Instant::now();
    let opts = FlexionOptions::from_model(&model, solver);
    match run_with_stats(&model, &opts) {
        Ok((rec, stats)) => {
            eprintln!("run {:?}; iterations {}", t.elapsed(), stats.iter().map(|s| s.iterations).sum::<usize>());
            let cols = ["driver_deg", "flexion_deg", "aMCL_force_N", "iMCL_force_N", "pMCL_force_N", "aLCL_force_N", "sLCL_force_N", "pLCL_force_N", "medial_contact_N", "lateral_contact_N", "tibia_varus_deg", "internal_rotation_deg", "anterior_mm"];
            println!("{}", cols.join("\t"));
            for r in rec.rows.iter().step_by(5) {
                let v: Vec<String> = cols.iter().map(|c| format!("{:.2}", r[rec.index(c).unwrap()].unwrap_or(f64::NAN))).collect();
                println!("{}", v.join("\t"));
            }
        }
        Err(e) => eprintln!("error after {:?}: {e}", t.elapsed()),
    }
}
