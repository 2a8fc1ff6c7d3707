//! Writing result files whole or not at all: temp file + rename, refusing to replace an
//! existing file without `--force`, and the JSON metadata sidecar.

use anyhow::{bail, Context, Result};
use genu_core::scenario::variations::Outcome;
use std::path::{Path, PathBuf};

/// Refuses to overwrite `path` unless `force`, and a folder always.
pub fn check_writable(path: &Path, force: bool) -> Result<()> {
    if path.is_dir() {
        bail!(
            "{} is a folder, not a file: name the file to write in it (e.g. {}/…)",
            path.display(),
            path.display()
        );
    }
    if path.exists() && !force {
        bail!("{} exists; pass --force to replace it", path.display());
    }
    Ok(())
}

/// Creates the folder `dir` (and its parents) unless it exists; refuses a file in its place.
pub fn ensure_folder(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        bail!(
            "{} is a file, not a folder: name the folder to write into",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))
}

/// Writes `bytes` to `path` atomically (a temporary file beside it, then a rename). On
/// failure neither `path` nor the temporary file is left changed or behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    ensure_folder(dir)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp: PathBuf = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    let written = std::fs::write(&tmp, bytes)
        .with_context(|| format!("cannot write {}", tmp.display()))
        .and_then(|()| {
            std::fs::rename(&tmp, path)
                .with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))
        });
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written
}

/// The sidecar path: `<out>.json`.
pub fn sidecar(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// Encodes RGBA pixels (`width × height`, row-major) as a PNG carrying `text` as tEXt chunks
/// (e.g. `Software` = genu's version, `Description` = the configuration).
pub fn png_with_text(
    rgba: &[u8],
    width: u32,
    height: u32,
    text: &[(&str, String)],
) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        for (k, v) in text {
            enc.add_text_chunk(k.to_string(), v.clone())
                .context("cannot add the PNG text")?;
        }
        let mut w = enc.write_header().context("cannot write the PNG header")?;
        w.write_image_data(rgba).context("cannot encode the PNG")?;
    }
    Ok(out)
}

/// The PNG text every image genu writes carries: its version and the configuration shown.
pub fn png_text(configuration: &str) -> Vec<(&'static str, String)> {
    vec![
        ("Software", format!("genu {}", env!("CARGO_PKG_VERSION"))),
        ("Description", configuration.to_string()),
    ]
}

/// A sweep's long-format CSV: `varus_deg,slope_deg,thickness_mm,status` in front of the
/// runs' own `columns`, each configuration's rows in the sweep's order; a failed configuration
/// keeps the rows solved before its failure and a row at the failing angle, all with the
/// `status` `failed: <reason>` (one row with empty cells if it failed before its first angle).
/// Returns the text and the number of failures.
pub fn sweep_csv(columns: &[String], outcomes: &[Outcome]) -> (String, usize) {
    let blocks: Vec<Block> = outcomes.iter().map(block_of).collect();
    long_csv_of_blocks(columns, &blocks)
}

/// A sweep outcome's part of the long CSV.
fn block_of(o: &Outcome) -> Block {
    let c = o.variation;
    match &o.flexion {
        Err(e) => (c, Err((String::new(), e.to_string()))),
        Ok(f) => match &f.error {
            None => (c, Ok(long_csv_block(&c, &f.record))),
            Some(e) => {
                let reason = e.to_string();
                let lines = long_csv_failed_block(&c, &f.record, f.failed_at_deg, &reason);
                (c, Err((lines, reason)))
            }
        },
    }
}

/// One successful configuration's lines of the long CSV (see [`sweep_csv`]).
fn long_csv_block(c: &genu_core::model::Variation, rec: &genu_core::record::Record) -> String {
    let mut s = String::with_capacity(rec.rows.len() * (rec.columns.len() + 4) * 12);
    rec.write_rows(&mut s, &format!("{},ok,", config_cells(c)));
    s
}

/// A failed configuration's lines of the long CSV: the rows of the angles solved before the
/// failure, then a row at the failing angle with only `driver_deg` (none if the run failed
/// before its first angle), all with the `status` `failed: <reason>`.
fn long_csv_failed_block(
    c: &genu_core::model::Variation,
    partial: &genu_core::record::Record,
    failed_at_deg: Option<f64>,
    reason: &str,
) -> String {
    let front = format!("{},{},", config_cells(c), failed_status(reason));
    let mut s = String::new();
    partial.write_rows(&mut s, &front);
    if let Some(a) = failed_at_deg {
        s.push_str(&format!(
            "{front}{a}{}\n",
            ",".repeat(partial.columns.len().saturating_sub(1))
        ));
    }
    s
}

/// The `status` cell of a failure: `failed: <reason>`, its commas, quotes and line breaks
/// made harmless.
fn failed_status(reason: &str) -> String {
    format!("failed: {}", reason.replace([',', '\n', '"'], ";"))
}

/// A configuration's cells in front of its rows: `varus_deg,slope_deg,thickness_mm`.
fn config_cells(c: &genu_core::model::Variation) -> String {
    format!("{},{},{}", c.varus_deg, c.slope_deg, c.thickness_mm)
}

/// One configuration's part of a long CSV: its lines ([`long_csv_block`]), or, for a failed
/// run, its lines ([`long_csv_failed_block`]; empty if it failed before its first row) and the
/// reason.
type Block = (
    genu_core::model::Variation,
    std::result::Result<String, (String, String)>,
);

/// The long CSV from each configuration's [`Block`], under the runs' `columns`. Returns the
/// text and the number of failures.
fn long_csv_of_blocks(columns: &[String], blocks: &[Block]) -> (String, usize) {
    let mut csv = format!(
        "varus_deg,slope_deg,thickness_mm,status,{}\n",
        columns.join(",")
    );
    csv.reserve(
        blocks
            .iter()
            .map(|(_, b)| b.as_ref().map_or_else(|(l, _)| l.len(), |b| b.len()))
            .sum(),
    );
    let mut failures = 0;
    for (c, b) in blocks {
        match b {
            Ok(lines) => csv.push_str(lines),
            Err((lines, e)) => {
                failures += 1;
                if lines.is_empty() {
                    csv.push_str(&format!(
                        "{},{}{}\n",
                        config_cells(c),
                        failed_status(e),
                        ",".repeat(columns.len())
                    ));
                } else {
                    csv.push_str(lines);
                }
            }
        }
    }
    (csv, failures)
}

#[cfg(test)]
mod tests {
    use super::*;
    use genu_core::model::Variation;
    use genu_core::record::Record;
    use genu_core::scenario::passive_flexion::{Flexion, FlexionOptions, Solver};

    /// A folder given as the output is refused before any work, with or without `--force`,
    /// saying so; a write that fails at its rename (onto a folder) leaves the
    /// folder as it was and no temporary file beside it.
    #[test]
    fn a_folder_is_not_an_output_file_and_a_failed_write_leaves_nothing() {
        let root = std::env::temp_dir().join(format!("genu-output-{}", std::process::id()));
        let folder = root.join("runs");
        std::fs::create_dir_all(&folder).unwrap();
        for force in [false, true] {
            let e = check_writable(&folder, force).unwrap_err().to_string();
            assert!(e.contains("is a folder, not a file"), "{e}");
        }
        assert!(write_atomic(&folder, b"x").is_err());
        // and a file where a folder is wanted
        let file = root.join("runs.txt");
        std::fs::write(&file, b"").unwrap();
        let e = write_atomic(&file.join("run.csv"), b"x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file, not a folder"), "{e}");
        std::fs::remove_file(&file).unwrap();
        assert!(folder.is_dir());
        let left: Vec<_> = std::fs::read_dir(&root)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("runs")]);
        assert_eq!(std::fs::read_dir(&folder).unwrap().count(), 0);
        std::fs::remove_dir_all(&root).unwrap();
    }

    /// A sweep's long CSV: each configuration's rows behind its configuration and `ok`; a
    /// failed one as a single row naming the reason (its commas, quotes and line breaks made
    /// harmless) with every result cell empty, counted as a failure.
    #[test]
    fn long_csv_marks_a_failed_configuration_in_its_row() {
        let mut rec = Record::new(vec!["driver_deg".into(), "aMCL_force_N".into()]);
        rec.rows.push(vec![Some(5.0), Some(12.5)]);
        rec.rows.push(vec![Some(6.0), None]);
        let ok = Variation {
            varus_deg: 2.0,
            ..Default::default()
        };
        let bad = Variation {
            thickness_mm: -1.5,
            ..Default::default()
        };
        let reason = genu_core::Error::InvalidParameter {
            name: "model".into(),
            message: "no convergence at driver 37.0°, residual 2.1 N\n\"x\"".into(),
        };
        let flexion = Flexion {
            record: rec.clone(),
            stats: Vec::new(),
            opts: FlexionOptions {
                start_deg: 5.0,
                end_deg: 6.0,
                step_deg: 1.0,
                solver: Solver::QuasiStatic,
                static_options: Default::default(),
                dynamic_options: Default::default(),
                liftoff_n: 1.0,
            },
            failed_at_deg: None,
            error: None,
            first_failure: None,
        };
        let outcomes = vec![
            Outcome {
                variation: ok,
                flexion: Ok(flexion),
            },
            Outcome {
                variation: bad,
                flexion: Err(reason),
            },
        ];
        let (csv, failures) = sweep_csv(&rec.columns, &outcomes);
        assert_eq!(failures, 1);
        assert_eq!(
            csv,
            "varus_deg,slope_deg,thickness_mm,status,driver_deg,aMCL_force_N\n\
             2,0,0,ok,5,12.5\n\
             2,0,0,ok,6,\n\
             0,0,-1.5,failed: invalid parameter model: no convergence at driver 37.0°; residual 2.1 N;;x;,,\n"
        );
        // every line has the header's number of cells
        assert!(csv.lines().all(|l| l.split(',').count() == 6), "{csv}");
    }

    /// A configuration that failed at some angle keeps the rows solved before it, and a row at
    /// the failing angle, all marked with the failure.
    #[test]
    fn a_failed_configuration_keeps_its_rows_before_the_failure() {
        let mut partial = Record::new(vec![
            "driver_deg".into(),
            "aMCL_force_N".into(),
            "total_contact_N".into(),
        ]);
        partial.rows.push(vec![Some(5.0), Some(12.5), Some(80.0)]);
        partial.rows.push(vec![Some(6.0), Some(12.0), Some(79.5)]);
        let bad = Variation {
            varus_deg: 4.0,
            slope_deg: -6.0,
            thickness_mm: -3.0,
        };
        let lines = long_csv_failed_block(
            &bad,
            &partial,
            Some(7.0),
            "did not converge at driver 7.0°, residual 20 N",
        );
        let blocks = vec![(bad, Err((lines, "did not converge".to_string())))];
        let (csv, failures) = long_csv_of_blocks(&partial.columns, &blocks);
        assert_eq!(failures, 1);
        let status = "failed: did not converge at driver 7.0°; residual 20 N";
        assert_eq!(
            csv,
            format!(
                "varus_deg,slope_deg,thickness_mm,status,driver_deg,aMCL_force_N,total_contact_N\n\
                 4,-6,-3,{status},5,12.5,80\n\
                 4,-6,-3,{status},6,12,79.5\n\
                 4,-6,-3,{status},7,,\n"
            )
        );
        // a run that failed before its first angle: one row, no angle
        let lines = long_csv_failed_block(&bad, &Record::new(partial.columns.clone()), None, "x");
        assert_eq!(lines, "");
    }
}
