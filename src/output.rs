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

/// `img` encoded as PNG and written whole or not at all ([`write_atomic`]).
pub fn write_png(path: &Path, img: &image::RgbImage) -> Result<()> {
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    write_atomic(path, &png)
}

/// The drawing area a figure is drawn on.
pub type Canvas<'a> =
    plotters::drawing::DrawingArea<plotters::backend::BitMapBackend<'a>, plotters::coord::Shift>;

/// Draws a `w` × `h` figure with `draw` (plotters, on a white buffer) and writes it to `path`
/// as PNG, whole or not at all.
pub fn draw_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Canvas<'_>) -> Result<()>,
) -> Result<()> {
    let png = png_bytes(size, draw).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    write_atomic(path, &png)
}

/// Draws a `w` × `h` figure with `draw` (plotters, on a white buffer): its PNG bytes.
pub fn png_bytes(
    (w, h): (u32, u32),
    draw: impl FnOnce(&Canvas<'_>) -> Result<()>,
) -> Result<Vec<u8>> {
    use plotters::prelude::*;
    let mut rgb = vec![255u8; w as usize * h as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        draw(&root)?;
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    let img = image::RgbImage::from_raw(w, h, rgb)
        .ok_or_else(|| anyhow::anyhow!("the figure's buffer is not {w} × {h}"))?;
    let mut png = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)?;
    Ok(png)
}

/// Writes `bytes` to `path` atomically (a temporary file beside it, then a rename). On
/// failure neither `path` nor the temporary file is left changed or behind; temporaries an
/// earlier, interrupted genu left for `path` are removed first.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = Temporary::write(path, bytes)?;
    tmp.land()
}

/// Writes a result `path` and its metadata sidecar (`<path>.json`, [`sidecar`]) so that they
/// land together or not at all: both are written whole to temporaries first; then an old
/// result at `path` is removed, the sidecar put in place and the result last. Whenever the
/// folder holds a result, its sidecar beside it is its own; an interruption leaves at most a
/// sidecar without a result (and temporaries, removed by the next write). The sidecar gets
/// `result: { file, bytes, sha256 }` so a reader can check the pair (`sha256sum`).
pub fn write_with_sidecar(path: &Path, bytes: &[u8], meta: &serde_json::Value) -> Result<()> {
    write_with_sidecar_until(path, bytes, meta, usize::MAX)
}

/// [`write_with_sidecar`], stopping as a kill would (leaving its temporaries) after `steps`
/// of its four steps: write the result's temporary, write the sidecar's, remove the old
/// result, put the sidecar in place (then the result).
fn write_with_sidecar_until(
    path: &Path,
    bytes: &[u8],
    meta: &serde_json::Value,
    steps: usize,
) -> Result<()> {
    let mut meta = meta.clone();
    meta["result"] = serde_json::json!({
        "file": path.file_name().map(|n| n.to_string_lossy().into_owned()),
        "bytes": bytes.len(),
        "sha256": sha256_hex(bytes),
    });
    let side = sidecar(path);
    let result = Temporary::write(path, bytes)?;
    if steps == 1 {
        result.abandon();
        return Ok(());
    }
    let side_tmp = Temporary::write(&side, serde_json::to_string_pretty(&meta)?.as_bytes())?;
    if path.exists() && steps > 2 {
        std::fs::remove_file(path).with_context(|| format!("cannot replace {}", path.display()))?;
    }
    if steps <= 3 {
        result.abandon();
        side_tmp.abandon();
        return Ok(());
    }
    side_tmp.land()?;
    if steps == 4 {
        result.abandon();
        return Ok(());
    }
    result.land().inspect_err(|_| {
        // no sidecar without its result
        let _ = std::fs::remove_file(&side);
    })
}

/// The SHA-256 of `bytes`, in lowercase hex (as `sha256sum` prints it).
pub fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// A file written whole beside its destination, `.<name>.tmp-<pid>-<n>`, removed when
/// dropped unless [`Temporary::land`] moved it into place.
struct Temporary {
    tmp: PathBuf,
    dest: PathBuf,
}

/// The prefix of genu's temporaries for the file `name`.
fn temporary_prefix(name: &str) -> String {
    format!(".{name}.tmp-")
}

impl Temporary {
    /// Writes `bytes` to a new temporary beside `dest` (creating its folder), after removing
    /// the stale temporaries of `dest`.
    fn write(dest: &Path, bytes: &[u8]) -> Result<Temporary> {
        static COUNT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let dir = dest
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        ensure_folder(dir)?;
        let name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        remove_stale_temporaries(dir, &name);
        let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = dir.join(format!(
            "{}{}-{n}",
            temporary_prefix(&name),
            std::process::id()
        ));
        let t = Temporary {
            tmp,
            dest: dest.to_path_buf(),
        };
        (|| -> std::io::Result<()> {
            use std::io::Write;
            let mut f = std::fs::File::create(&t.tmp)?;
            f.write_all(bytes)?;
            f.sync_all()
        })()
        .with_context(|| format!("cannot write {}", t.tmp.display()))?;
        Ok(t)
    }

    /// Leaves the temporary where it is (as a killed process would).
    fn abandon(self) {
        std::mem::forget(self);
    }

    /// Moves the temporary into place.
    fn land(self) -> Result<()> {
        std::fs::rename(&self.tmp, &self.dest).with_context(|| {
            format!(
                "cannot move {} to {}",
                self.tmp.display(),
                self.dest.display()
            )
        })
        // on failure, drop removes the temporary
    }
}

impl Drop for Temporary {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.tmp);
    }
}

/// Removes the temporaries genu left for the file `name` in `dir` when a run writing it was
/// interrupted: those of a process that is gone (on Linux, no `/proc/<pid>`; elsewhere,
/// older than an hour) or of this one (it writes a file once at a time).
fn remove_stale_temporaries(dir: &Path, name: &str) {
    let prefix = temporary_prefix(name);
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let file = e.file_name();
        let Some(rest) = file.to_str().and_then(|f| f.strip_prefix(&prefix)) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        let gone = if pid == std::process::id() {
            true
        } else if Path::new("/proc/self").exists() {
            !Path::new("/proc").join(pid.to_string()).exists()
        } else {
            e.metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age > std::time::Duration::from_secs(3600))
        };
        if gone {
            let _ = std::fs::remove_file(e.path());
        }
    }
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

/// A sweep's long-format CSV: the levers' columns ([`config_header`]) and `status` in front
/// of the runs' own `columns`, each configuration's rows in the sweep's order; a failed configuration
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
pub fn failed_status(reason: &str) -> String {
    format!("failed: {}", reason.replace([',', '\n', '"'], ";"))
}

/// A configuration's cells in front of its rows: every lever's value
/// ([`config_header`]).
fn config_cells(c: &genu_core::model::Variation) -> String {
    genu_core::model::Variation::LEVERS
        .iter()
        .map(|l| l.get(c).to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// The levers' columns of a sweep's CSV: `varus_deg,slope_deg,thickness_mm,
/// tibial_rotation_deg,femoral_rotation_deg,femoral_flexion_deg,distal_resection_mm,
/// posterior_resection_mm` (the fields of [`genu_core::model::Variation`]).
pub fn config_header() -> String {
    genu_core::model::Variation::LEVERS
        .iter()
        .map(|l| l.field)
        .collect::<Vec<_>>()
        .join(",")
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
    let mut csv = format!("{},status,{}\n", config_header(), columns.join(","));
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

    /// The files in `dir`, sorted.
    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// Whether `dir` is in a state a reader can trust: a result present has its sidecar, and
    /// the sidecar names the result's bytes.
    fn consistent(dir: &Path) -> bool {
        let csv = dir.join("run.csv");
        if !csv.exists() {
            return true;
        }
        let Ok(side) = std::fs::read_to_string(sidecar(&csv)) else {
            return false;
        };
        let meta: serde_json::Value = serde_json::from_str(&side).unwrap();
        meta["result"]["sha256"] == sha256_hex(&std::fs::read(&csv).unwrap()).as_str()
    }

    /// A result and its sidecar replacing an old pair, killed after each step in turn: at
    /// every point the folder holds the old pair, no result, or the new pair — never a result
    /// with a sidecar not its own — and the next write removes what the kill left behind.
    #[test]
    fn a_result_and_its_sidecar_land_together() {
        let dir = std::env::temp_dir().join(format!("genu-pair-{}", std::process::id()));
        let csv = dir.join("run.csv");
        for steps in 0..=5 {
            let _ = std::fs::remove_dir_all(&dir);
            write_with_sidecar(&csv, b"old\n", &serde_json::json!({ "n": 1 })).unwrap();
            assert!(consistent(&dir));
            if steps > 0 {
                write_with_sidecar_until(&csv, b"new\n", &serde_json::json!({ "n": 2 }), steps)
                    .unwrap();
            }
            assert!(consistent(&dir), "after {steps} steps: {:?}", listing(&dir));
            let has_result = csv.exists();
            assert_eq!(
                has_result,
                !(3..=4).contains(&steps),
                "after {steps} steps: {:?}",
                listing(&dir)
            );
            // the next run cleans up and lands
            write_with_sidecar(&csv, b"next\n", &serde_json::json!({ "n": 3 })).unwrap();
            assert_eq!(
                listing(&dir),
                ["run.csv", "run.csv.json"],
                "after {steps} steps"
            );
            assert_eq!(std::fs::read(&csv).unwrap(), b"next\n");
            let meta: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(sidecar(&csv)).unwrap()).unwrap();
            assert_eq!(meta["n"], 3);
            assert_eq!(meta["result"]["bytes"], 5);
            assert_eq!(meta["result"]["file"], "run.csv");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Temporaries of a process that is gone are removed by the next write of the same file;
    /// those of a live process, or of another file, are left alone.
    #[test]
    #[cfg(target_os = "linux")]
    fn stale_temporaries_are_removed_and_live_ones_kept() {
        let dir = std::env::temp_dir().join(format!("genu-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for f in [
            ".run.csv.tmp-4194305-0",
            ".run.csv.tmp-1-0",
            ".other.csv.tmp-4194305-0",
        ] {
            std::fs::write(dir.join(f), b"partial").unwrap();
        }
        write_atomic(&dir.join("run.csv"), b"x").unwrap();
        assert_eq!(
            listing(&dir),
            [".other.csv.tmp-4194305-0", ".run.csv.tmp-1-0", "run.csv"]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// The hash is SHA-256 as `sha256sum` prints it.
    #[test]
    fn sha256_matches_the_standard_vector() {
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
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
                threads: 1,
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
            "varus_deg,slope_deg,thickness_mm,tibial_rotation_deg,femoral_rotation_deg,femoral_flexion_deg,distal_resection_mm,posterior_resection_mm,size_step,status,driver_deg,aMCL_force_N\n\
             2,0,0,0,0,0,0,0,0,ok,5,12.5\n\
             2,0,0,0,0,0,0,0,0,ok,6,\n\
             0,0,-1.5,0,0,0,0,0,0,failed: invalid parameter model: no convergence at driver 37.0°; residual 2.1 N;;x;,,\n"
        );
        // every line has the header's number of cells
        assert!(csv.lines().all(|l| l.split(',').count() == 12), "{csv}");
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
            ..Default::default()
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
                "varus_deg,slope_deg,thickness_mm,tibial_rotation_deg,femoral_rotation_deg,femoral_flexion_deg,distal_resection_mm,posterior_resection_mm,size_step,status,driver_deg,aMCL_force_N,total_contact_N\n\
                 4,-6,-3,0,0,0,0,0,0,{status},5,12.5,80\n\
                 4,-6,-3,0,0,0,0,0,0,{status},6,12,79.5\n\
                 4,-6,-3,0,0,0,0,0,0,{status},7,,\n"
            )
        );
        // a run that failed before its first angle: one row, no angle
        let lines = long_csv_failed_block(&bad, &Record::new(partial.columns.clone()), None, "x");
        assert_eq!(lines, "");
    }
}
