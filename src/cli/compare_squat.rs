//! `genu compare-squat`: the built-in squat on both inserts, their curves overlaid (thesis
//! Figs. 43–45) and their pressure maps on one scale (Fig. 46), with both runs' CSVs.

use crate::output::{check_writable, ensure_folder, write_atomic};
use anyhow::{anyhow, Result};
use clap::Args;
use genu_core::scenario::squat::Squat;
use std::path::PathBuf;
use std::time::Instant;

#[derive(Args, Debug)]
pub(super) struct CompareSquatArgs {
    /// Output folder: squat_mp.csv, squat_uc.csv (as `genu squat` writes), their pressure
    /// and by-degree CSVs, fig43_45_squat.png (rotation, condyle positions and tibiofemoral force over
    /// flexion, MP dashed, UC solid) and fig46_pressure.png (both inserts at 10°, 45°, 90° on
    /// one MPa scale).
    #[arg(long, default_value = ".")]
    pub(super) out: PathBuf,
    /// Replace existing output files.
    #[arg(long)]
    pub(super) force: bool,
}

/// Runs `genu compare-squat`.
pub(super) fn run_compare(a: CompareSquatArgs) -> Result<()> {
    ensure_folder(&a.out)?;
    let files = [
        "squat_mp.csv",
        "squat_uc.csv",
        "squat_mp_pressure.csv",
        "squat_uc_pressure.csv",
        "squat_mp_degrees.csv",
        "squat_uc_degrees.csv",
        "fig43_45_squat.png",
        "fig46_pressure.png",
    ];
    for f in files {
        check_writable(&a.out.join(f), a.force)?;
    }
    let t = Instant::now();
    let mut it = crate::squats::run_builtin().into_iter();
    let mut next = |d: &str| -> Result<Squat> {
        it.next()
            .ok_or_else(|| anyhow!("no squat {d}"))?
            .map_err(|e| anyhow!(e))
    };
    let (mp, uc) = (next("mp")?, next("uc")?);
    let ms = t.elapsed().as_secs_f64() * 1e3;
    for (name, s) in [("mp", &mp), ("uc", &uc)] {
        write_atomic(
            &a.out.join(format!("squat_{name}.csv")),
            s.record.to_csv().as_bytes(),
        )?;
        write_atomic(
            &a.out.join(format!("squat_{name}_pressure.csv")),
            s.pressure_csv().as_bytes(),
        )?;
        write_atomic(
            &a.out.join(format!("squat_{name}_degrees.csv")),
            s.by_degree().to_csv().as_bytes(),
        )?;
    }
    crate::squat_figures::draw(
        &[("MP", &mp.record), ("UC", &uc.record)],
        crate::squats::DESCENT_START_S,
        &a.out.join("fig43_45_squat.png"),
    )?;
    // both inserts' maps on one scale: MP's above, UC's below
    let flex = [10.0, 45.0, 90.0];
    let top =
        crate::pressure_map::largest(&mp, &flex).max(crate::pressure_map::largest(&uc, &flex));
    let tmp_mp = a.out.join(".fig46_mp.png");
    let tmp_uc = a.out.join(".fig46_uc.png");
    crate::pressure_map::draw(&mp, &flex, "medial-pivot (MP)", 2.8, Some(top), &tmp_mp)?;
    crate::pressure_map::draw(&uc, &flex, "ultra-congruent (UC)", 2.8, Some(top), &tmp_uc)?;
    let (im, iu) = (
        image::open(&tmp_mp)?.to_rgb8(),
        image::open(&tmp_uc)?.to_rgb8(),
    );
    let mut both = image::RgbImage::new(im.width(), im.height() + iu.height());
    image::imageops::replace(&mut both, &im, 0, 0);
    image::imageops::replace(&mut both, &iu, 0, im.height() as i64);
    crate::output::write_png(&a.out.join("fig46_pressure.png"), &both)?;
    let _ = std::fs::remove_file(&tmp_mp);
    let _ = std::fs::remove_file(&tmp_uc);
    let last = |s: &Squat, c: &str| {
        s.record
            .values(c)
            .and_then(|v| v.last().copied())
            .unwrap_or(f64::NAN)
    };
    eprintln!(
        "compared in {ms:.0} ms: at 90° TF MP {:.0} N, UC {:.0} N; peak pressure MP {:.1}, UC {:.1} MPa; internal rotation MP {:.1}°, UC {:.1}°; wrote {} files to {}",
        last(&mp, "tf_force_filt_N"),
        last(&uc, "tf_force_filt_N"),
        last(&mp, "tf_medial_peak_MPa").max(last(&mp, "tf_lateral_peak_MPa")),
        last(&uc, "tf_medial_peak_MPa").max(last(&uc, "tf_lateral_peak_MPa")),
        last(&mp, "internal_rotation_deg"),
        last(&uc, "internal_rotation_deg"),
        files.len(),
        a.out.display()
    );
    Ok(())
}
