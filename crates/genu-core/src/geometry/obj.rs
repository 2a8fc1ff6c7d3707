//! OBJ files: a check of every face's indices, then tobj (in double precision: a mesh in
//! metres read as f32 would round its vertices by ≈ 1 nm).
//!
//! tobj resolves a negative (relative) index `-k` as `count - k` in `usize` without a range
//! check, and multiplies texture and normal indices unchecked: an index outside the file's
//! lists (`f 1/-11`, `f 1/99999999999999999999`) wraps or overflows inside it — a panic in
//! builds with overflow checks, an out-of-range read attempt otherwise. So genu reads the
//! face lines first, as tobj does (a line's first word `v`, `vt`, `vn`, `f` or `l`; the
//! lists counted up to that line), and refuses any index that does not name an element of
//! its list, with the line; it also counts the triangles the faces make before anything
//! holds them.

use crate::budget::MAX_TRIANGLES;
use crate::error::{Error, Result};
use crate::math::Vec3;
use std::path::Path;

fn err(name: &Path, message: impl Into<String>) -> Error {
    Error::Mesh {
        file: name.to_path_buf(),
        message: message.into(),
    }
}

/// The vertices and triangles of an OBJ file's bytes (file units; polygons fanned).
pub(crate) fn read(bytes: &[u8], name: &Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>)> {
    check_indices(bytes, name)?;
    let mut reader = std::io::BufReader::new(bytes);
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ..Default::default()
    };
    let (models, _) = tobj::load_obj_buf(&mut reader, &opts, |_| Ok(Default::default()))
        .map_err(|e| err(name, format!("not a readable OBJ file: {e}")))?;
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for m in &models {
        let base = vertices.len() as u32;
        for p in m.mesh.positions.chunks_exact(3) {
            vertices.push(Vec3::new(p[0], p[1], p[2]));
        }
        for f in m.mesh.indices.chunks_exact(3) {
            faces.push([base + f[0], base + f[1], base + f[2]]);
        }
    }
    if faces.is_empty() {
        return Err(err(name, "OBJ file has no triangles"));
    }
    Ok((vertices, faces))
}

/// Checks every index of every `f` and `l` line against its list: a positive index at most
/// the list's length in the whole file, a negative one at most the length so far, never 0;
/// and at most [`MAX_TRIANGLES`] triangles in all. Lines are split as tobj splits them
/// (`BufRead::lines`, `str::split_whitespace`); tobj stops at the first line that is not
/// UTF-8, and so does the check.
fn check_indices(bytes: &[u8], name: &Path) -> Result<()> {
    let lines = || {
        bytes
            .split(|&b| b == b'\n')
            .map_while(|l| std::str::from_utf8(l).ok())
    };
    let slot_of = |word: Option<&str>| match word {
        Some("v") => Some(0),
        Some("vt") => Some(1),
        Some("vn") => Some(2),
        _ => None,
    };
    // list lengths in the whole file, and up to the line being checked: positions, texture
    // coordinates, normals
    let mut total = [0u64; 3];
    for line in lines() {
        if let Some(s) = slot_of(line.split_whitespace().next()) {
            total[s] += 1;
        }
    }
    const LIST: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    let mut seen = [0u64; 3];
    let mut triangles = 0u64;
    for (k, line) in lines().enumerate() {
        let at = |m: String| err(name, format!("line {}: {m}", k + 1));
        let mut words = line.split_whitespace();
        let first = words.next();
        if let Some(s) = slot_of(first) {
            seen[s] += 1;
            continue;
        }
        if !matches!(first, Some("f") | Some("l")) {
            continue;
        }
        let mut corners = 0u64;
        for corner in words {
            corners += 1;
            for (slot, part) in corner.split('/').enumerate() {
                if part.is_empty() {
                    continue;
                }
                if slot > 2 {
                    return Err(at(format!(
                        "face corner '{corner}' has more than three indices (v/vt/vn)"
                    )));
                }
                // what is not a number tobj refuses itself
                let Ok(i) = part.parse::<i64>() else {
                    continue;
                };
                let ok = match i {
                    0 => false,
                    i if i > 0 => i as u64 <= total[slot],
                    i => i.unsigned_abs() <= seen[slot],
                };
                if !ok {
                    let (n, so_far) = if i < 0 {
                        (seen[slot], " before this line")
                    } else {
                        (total[slot], "")
                    };
                    return Err(at(format!(
                        "{} index {i} names no {}: the file has {n}{so_far} (indices count from 1, or back from -1)",
                        LIST[slot], LIST[slot]
                    )));
                }
            }
        }
        if first == Some("f") {
            triangles += corners.saturating_sub(2);
            if triangles > MAX_TRIANGLES as u64 {
                return Err(at(format!(
                    "the faces so far make more than {MAX_TRIANGLES} triangles, the most a mesh may have (decimate the mesh)"
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_text(text: &str) -> Result<(Vec<Vec3>, Vec<[u32; 3]>)> {
        read(text.as_bytes(), Path::new("t.obj"))
    }

    const SQUARE: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\n";

    /// Relative and absolute indices that name elements are read; a quad is two triangles.
    #[test]
    fn valid_indices_are_read() {
        let (v, f) = read_text(&format!("{SQUARE}f -4/-1/-1 -3/1/1 -2 -1\n")).unwrap();
        assert_eq!((v.len(), f.len()), (4, 2));
        let (_, f) = read_text(&format!("{SQUARE}f 1//1 2//1 3//1\n")).unwrap();
        assert_eq!(f.len(), 1);
    }

    /// Indices out of their list (the tobj overflow cases) are refused with the line.
    #[test]
    fn out_of_range_indices_name_their_line() {
        let cases = [
            ("f 1/-11 2/1 3/1", "line 7: texture coordinate index -11 names no texture coordinate: the file has 1 before this line"),
            ("f 1//-2 2//1 3//1", "line 7: normal index -2 names no normal: the file has 1 before this line"),
            ("f 1/9223372036854775807 2 3", "line 7: texture coordinate index 9223372036854775807 names no texture coordinate: the file has 1"),
            ("f 0 1 2", "line 7: vertex index 0 names no vertex"),
            ("f 1 2 5", "line 7: vertex index 5 names no vertex: the file has 4"),
            ("f -5 1 2", "line 7: vertex index -5 names no vertex: the file has 4 before this line"),
            ("f 1/1/1/1 2 3", "line 7: face corner '1/1/1/1' has more than three indices"),
        ];
        for (face, want) in cases {
            let e = read_text(&format!("{SQUARE}{face}\n"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(want), "{face}: {e}");
        }
    }

    /// A relative index counts back from the line it is on, not from the file's end.
    #[test]
    fn relative_indices_count_from_their_line() {
        let e = read_text("v 0 0 0\nv 1 0 0\nf -1 -2 -3\nv 0 1 0\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 3: vertex index -3 names no vertex: the file has 2 before this line"),
            "{e}"
        );
    }

    /// Coordinates keep double precision: 0.0123456789012345 m survives to 1e-17 (as f32 it
    /// would move by up to 0.5 nm).
    #[test]
    fn coordinates_are_read_in_double_precision() {
        let (v, _) = read_text("v 0.0123456789012345 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        assert!((v[0].x - 0.0123456789012345).abs() < 1e-17, "{}", v[0].x);
    }
}
