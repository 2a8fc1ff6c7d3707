//! Writing result files whole or not at all: temp file + rename, refusing to replace an
//! existing file without `--force`, and the JSON metadata sidecar.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// Refuses to overwrite `path` unless `force`.
pub fn check_writable(path: &Path, force: bool) -> Result<()> {
    if path.exists() && !force {
        bail!("{} exists; pass --force to replace it", path.display());
    }
    Ok(())
}

/// Writes `bytes` to `path` atomically (a temporary file beside it, then a rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp: PathBuf = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot move {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// The sidecar path: `<out>.json`.
pub fn sidecar(path: &Path) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(".json");
    PathBuf::from(s)
}

/// Encodes RGBA pixels (`width × height`, row-major) as a PNG carrying `text` as tEXt chunks
/// (e.g. `Software` = genu's version, `Description` = the configuration).
pub fn png_with_text(rgba: &[u8], width: u32, height: u32, text: &[(&str, String)]) -> Result<Vec<u8>> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        for (k, v) in text {
            enc.add_text_chunk(k.to_string(), v.clone()).context("cannot add the PNG text")?;
        }
        let mut w = enc.write_header().context("cannot write the PNG header")?;
        w.write_image_data(rgba).context("cannot encode the PNG")?;
    }
    Ok(out)
}

/// The PNG text every image genu writes carries: its version and the configuration shown.
pub fn png_text(configuration: &str) -> Vec<(&'static str, String)> {
    vec![("Software", format!("genu {}", env!("CARGO_PKG_VERSION"))), ("Description", configuration.to_string())]
}
