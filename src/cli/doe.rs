//! `genu doe`: the contact parameters' design of experiments on the squat (thesis §2.3.3):
//! every combination of the factors' levels, each run scored by its tibiofemoral force's power
//! over 5–50 Hz, into one CSV (a row a run) and its sidecar.

use super::squat::{squat_source, Design as InsertDesign};
use super::sweep::progress_bar;
use crate::output::{check_writable, failed_status, sidecar, write_with_sidecar};
use anyhow::{bail, Result};
use clap::Args;
use genu_core::scenario::doe::{self, Design, Factor};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct DoeArgs {
    /// The built-in squat model's insert (ignored with --model).
    #[arg(long, value_enum, default_value = "uc")]
    design: InsertDesign,
    /// A squat model file (TOML with `[scenario] kind = "squat"`).
    #[arg(long)]
    model: Option<PathBuf>,
    /// A factor and its levels, `PATH[+PATH…]=L1,L2,…` (repeat for each factor; the first
    /// varies slowest). A path names a number of the model file as
    /// `<section>[.<name>].<field>`, in the file's units, e.g.
    /// `contact.pf.max_damping_ns_per_mm=20,60,180` or, both compartments together,
    /// `contact.tf_medial.max_damping_ns_per_mm+contact.tf_lateral.max_damping_ns_per_mm=125,375,1125`.
    #[arg(long = "factor", required = true)]
    factors: Vec<String>,
    /// The column scored (a squat output, e.g. tf_force_N, pf_force_N).
    #[arg(long, default_value = "tf_force_N")]
    signal: String,
    /// The band summed, `LO:HI` (Hz).
    #[arg(long, default_value = "5:50")]
    band: String,
    /// Welch's segment (samples; half overlapping; at the squat's 5 ms rows 64 samples are
    /// 0.32 s, 3.125 Hz bins).
    #[arg(long, default_value_t = 64)]
    segment: usize,
    /// Score from this time on (s; default: the descent's start, the controller's setpoint
    /// start — before it the leg settles from its assembly pose).
    #[arg(long, allow_negative_numbers = true)]
    from_s: Option<f64>,
    /// Worker threads (default: all cores); the table is the same for any number.
    #[arg(long)]
    threads: Option<usize>,
    /// Output CSV: `run`, each factor's level (its paths as the column), `band_power_<unit>2`
    /// (the signal's power in the band), `band_rms_<unit>` (its square root),
    /// `flexion_end_deg`, `end_s`, `<signal>_end`, `max_error_mm` (the hip from its setpoint),
    /// `best` (1 for the run with the least band power among those reaching the stop flexion),
    /// `status` (`ok` or `failed: <why>`, the measures then empty); a `<out>.json` sidecar.
    #[arg(long)]
    out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    force: bool,
}

/// `LO:HI` in hertz, 0 ≤ LO < HI.
fn parse_band(s: &str) -> Result<(f64, f64)> {
    let p: Vec<Option<f64>> = s
        .split(':')
        .map(|x| x.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match p.as_slice() {
        [Some(lo), Some(hi)] if *lo >= 0.0 && lo < hi => Ok((*lo, *hi)),
        _ => bail!("--band '{s}': expected LO:HI in Hz with 0 ≤ LO < HI, e.g. 5:50"),
    }
}

/// Runs `genu doe`.
pub(super) fn run(a: DoeArgs) -> Result<()> {
    check_writable(&a.out, a.force)?;
    let meta_path = sidecar(&a.out);
    check_writable(&meta_path, a.force)?;
    let factors: Vec<Factor> = a
        .factors
        .iter()
        .map(|f| f.parse())
        .collect::<genu_core::Result<_>>()?;
    let band_hz = parse_band(&a.band)?;
    if !(4..=65_536).contains(&a.segment) {
        bail!("--segment {}: expected 4 to 65536 samples", a.segment);
    }
    if let Some(t) = a.from_s {
        if !(t.is_finite() && t >= 0.0) {
            bail!("--from-s {t}: expected a time of 0 s or more");
        }
    }
    let threads = super::args::threads(a.threads)?;
    let source = squat_source(a.design, a.model.as_deref())?;
    let probe = source.model(&Default::default())?;
    let settings = genu_core::scenario::squat::SquatOptions::from_model(&probe)?.settings;
    let (_, _, mut welch) = Design::scoring();
    welch.segment_len = a.segment;
    welch.overlap = a.segment / 2;
    let design = Design {
        text: &source.text,
        name: &source.name,
        base: &source.base,
        factors: &factors,
        signal: a.signal.clone(),
        band_hz,
        welch,
        from_s: a.from_s,
        threads,
    };
    let total = doe::full_factorial(&factors)?.len();
    eprintln!(
        "genu doe: {} — {total} squats ({} factors, full factorial) on {threads} threads, {} over {}–{} Hz",
        probe.name,
        factors.len(),
        a.signal,
        band_hz.0,
        band_hz.1
    );
    let t = Instant::now();
    let tty = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let runs = doe::run(&design, &|done, total| {
        progress_bar(done, total, t.elapsed().as_secs_f64(), tty, "squats")
    })?;
    if tty {
        eprintln!();
    }
    let best = doe::best(&runs, settings.stop_flexion_deg);
    let unit = a.signal.rsplit_once('_').map_or("", |(_, u)| u);
    let mut csv = String::from("run");
    for f in &factors {
        csv.push(',');
        csv.push_str(&f.paths.join("+"));
    }
    csv.push_str(&format!(
        ",band_power_{unit}2,band_rms_{unit},flexion_end_deg,end_s,{}_end,max_error_mm,best,status\n",
        a.signal
    ));
    let mut failed = 0;
    for (i, r) in runs.iter().enumerate() {
        csv.push_str(&(i + 1).to_string());
        for l in &r.levels {
            csv.push_str(&format!(",{l}"));
        }
        match &r.result {
            Ok(m) => csv.push_str(&format!(
                ",{},{},{},{},{},{},{},ok\n",
                m.band_power,
                m.band_power.sqrt(),
                m.flexion_end_deg,
                m.end_s,
                m.signal_end,
                m.max_error_mm,
                u8::from(best == Some(i))
            )),
            Err(e) => {
                failed += 1;
                eprintln!("genu doe: run {} failed: {e}", i + 1);
                csv.push_str(&format!(",,,,,,,0,{}\n", failed_status(&e.to_string())));
            }
        }
    }
    // each factor's paths and level in run i, in the factors' order
    let levels_of = |i: usize| -> Vec<(String, f64)> {
        factors
            .iter()
            .zip(&runs[i].levels)
            .map(|(f, &l)| (f.paths.join("+"), l))
            .collect()
    };
    let meta = serde_json::json!({
        "genu_version": env!("CARGO_PKG_VERSION"),
        "model": crate::metadata::model_card(&probe),
        "design": {
            "kind": "full factorial (thesis §2.3.3), the first factor slowest",
            "factors": factors.iter().map(|f| serde_json::json!({ "paths": f.paths, "levels": f.levels })).collect::<Vec<_>>(),
            "runs": total, "threads": threads,
        },
        "scoring": {
            "signal": a.signal, "band_hz": [band_hz.0, band_hz.1],
            "from_s": a.from_s.map_or_else(|| serde_json::json!("the controller's setpoint start"), |t| serde_json::json!(t)),
            "psd": format!("Welch, Hann window, {} samples a segment ({:.3} Hz bins), half overlapping, each segment's least-squares line removed", welch.segment_len, 1.0 / (settings.record_every_s * welch.segment_len as f64)),
            "sample_rate_hz": 1.0 / settings.record_every_s,
        },
        "best": best.map(|i| serde_json::json!({ "run": i + 1,
            "levels": levels_of(i).into_iter().map(|(p, l)| serde_json::json!({ "paths": p, "level": l })).collect::<Vec<_>>() })),
        "failed": failed,
        "wall_s": t.elapsed().as_secs_f64(),
    });
    write_with_sidecar(&a.out, csv.as_bytes(), &meta)?;
    match best {
        Some(i) => {
            let m = runs[i].result.as_ref().expect("the best run succeeded");
            let set: Vec<String> = levels_of(i)
                .iter()
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            eprintln!(
                "genu doe: best run {} of {total}: {} ({:.4e} {unit}² in {}–{} Hz, {:.2} {unit} rms)",
                i + 1,
                set.join(", "),
                m.band_power,
                band_hz.0,
                band_hz.1,
                m.band_power.sqrt()
            );
        }
        None => eprintln!(
            "genu doe: no run reached the stop flexion of {}°",
            settings.stop_flexion_deg
        ),
    }
    eprintln!(
        "wrote {} ({total} runs, {failed} failed, {:.1} s) and {}",
        a.out.display(),
        t.elapsed().as_secs_f64(),
        meta_path.display()
    );
    if failed > 0 {
        bail!("{failed} of {total} runs failed (marked in the status column)");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::parse_band;

    #[test]
    fn a_band_is_lo_colon_hi_in_hertz() {
        assert_eq!(parse_band("5:50").unwrap(), (5.0, 50.0));
        for bad in ["50:5", "5", "a:b", "-1:5", "5:5", "1:2:3"] {
            assert!(
                parse_band(bad)
                    .unwrap_err()
                    .to_string()
                    .contains("expected LO:HI"),
                "{bad}"
            );
        }
    }
}
