//! Budgets: the stated limit of every quantity a file or flag controls, checked before
//! anything of that size is allocated or run, and the reader that takes a file only up to its
//! budget.
//!
//! | quantity | limit | checked at |
//! |---|---|---|
//! | model file | [`MAX_MODEL_BYTES`] | [`read_file`] in `Model::load` |
//! | mesh file | [`MAX_MESH_BYTES`] | [`read_file`] in `TriMesh::load` and the mesh cache |
//! | mesh triangles | [`MAX_TRIANGLES`] | the STL and OBJ readers, before their vertex lists |
//! | flexion rows | `passive_flexion::MAX_ROWS` | `passive_flexion::row_count` |
//! | sweep configurations | `variations::MAX_CONFIGURATIONS` | counted before they are built |
//! | sampled-contact grid nodes | [`MAX_GRID_NODES`] | `HeightGrid::from_mesh`, before its grid |
//! | simulated time of a drive | [`MAX_SIMULATED_S`] | the model's `drive.end_s` |
//! | integrator steps of a run | [`MAX_INTEGRATOR_STEPS`] | `Integrator::advance_to` |
//!
//! (Threads and iterations a flag sets are bounded where the flag is read.)

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// The largest model file read (bytes): a model is a page of TOML.
pub const MAX_MODEL_BYTES: u64 = 16 << 20;

/// The largest mesh file read (bytes): a binary STL of ≈ 10.7 million triangles, an ASCII STL
/// or OBJ of one to two million.
pub const MAX_MESH_BYTES: u64 = 512 << 20;

/// The most triangles a mesh may have.
pub const MAX_TRIANGLES: usize = 10_000_000;

/// The most nodes a sampled contact's height grid may have (≈ 2000 × 2000: an 80 mm
/// condyle at 0.04 mm).
pub const MAX_GRID_NODES: f64 = 4.0e6;

/// The latest end time a drive may have (s): an hour of simulated motion.
pub const MAX_SIMULATED_S: f64 = 3600.0;

/// The most integrator steps (accepted and rejected) one dynamic run may take: at the
/// largest step (5 ms) [`MAX_SIMULATED_S`] is 720 000 steps; a run that needs far more has
/// stalled on tiny steps.
pub const MAX_INTEGRATOR_STEPS: u64 = 5_000_000;

/// Reads the file `path` whole, refusing one of more than `limit` bytes (`what` names it in
/// the error: "mesh file"). A regular file is measured before it is read; anything else (a
/// pipe, a device) is read only up to `limit + 1` bytes, so an endless file ends in the error,
/// not in an exhausted memory.
pub fn read_file(path: &Path, limit: u64, what: &str) -> Result<Vec<u8>> {
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let too_large = |size: String| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "the {what} is {size}; at most {} are read",
                bytes_text(limit)
            ),
        ),
    };
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::other("a folder, not a file")));
    }
    if meta.is_file() && meta.len() > limit {
        return Err(too_large(bytes_text(meta.len())));
    }
    let mut bytes = Vec::new();
    if meta.is_file() {
        bytes.reserve_exact(meta.len() as usize);
    }
    file.take(limit + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(format!("larger than {}", bytes_text(limit))));
    }
    Ok(bytes)
}

/// A size in bytes as a reader would say it: `900 bytes`, `12.5 MiB`.
fn bytes_text(n: u64) -> String {
    if n < 1 << 20 {
        format!("{n} bytes")
    } else {
        format!("{:.1} MiB", n as f64 / (1u64 << 20) as f64)
    }
}

/// Reads the text file `path` whole within `limit` bytes (see [`read_file`]); text that is not
/// UTF-8 is an error naming the line of the first bad byte.
pub fn read_text(path: &Path, limit: u64, what: &str) -> Result<String> {
    let bytes = read_file(path, limit, what)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("line {line}: not UTF-8 text (byte {at})"),
            ),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, bytes: &[u8]) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("genu-budget-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    /// A regular file at the limit is read; one byte more is refused before it is read.
    #[test]
    fn regular_files_are_measured_first() {
        let p = temp("a.bin", &[7u8; 1000]);
        assert_eq!(read_file(&p, 1000, "mesh file").unwrap().len(), 1000);
        let e = read_file(&p, 999, "mesh file").unwrap_err().to_string();
        assert!(
            e.contains("the mesh file is 1000 bytes; at most 999 bytes are read"),
            "{e}"
        );
    }

    /// An endless device is read to its budget and refused.
    #[test]
    #[cfg(unix)]
    fn endless_files_end_at_the_budget() {
        let e = read_file(Path::new("/dev/zero"), 1 << 20, "mesh file")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("the mesh file is larger than 1.0 MiB; at most 1.0 MiB are read"),
            "{e}"
        );
    }

    /// Text that is not UTF-8 names its line.
    #[test]
    fn bad_text_names_its_line() {
        let p = temp("a.toml", b"a = 1\nb = \"\xff\"\n");
        let e = read_text(&p, 100, "model file").unwrap_err().to_string();
        assert!(e.contains("line 2: not UTF-8 text (byte 11)"), "{e}");
    }
}
