//! STL files, binary and ASCII, to an unwelded triangle list.
//!
//! Which of the two a file is goes by its size, not by its first word: a binary STL is the
//! 80-byte header, a little-endian `u32` triangle count `n` and `n` records of 50 bytes, so
//! its length is exactly `84 + 50 n`. Many CAD exporters begin a binary file's header with
//! `solid`, which is how an ASCII file begins; a file of that exact length is read as binary
//! whatever its header says, any other file starting with `solid` as ASCII.

use crate::budget::MAX_TRIANGLES;
use crate::error::{Error, Result};
use crate::math::Vec3;
use std::path::Path;

/// The header and count in front of a binary STL's records (bytes).
const HEAD: usize = 84;
/// One binary record: normal, three corners (12 `f32`) and a 2-byte attribute.
const RECORD: usize = 50;

fn err(name: &Path, message: impl Into<String>) -> Error {
    Error::Mesh {
        file: name.to_path_buf(),
        message: message.into(),
    }
}

/// The triangles of an STL file's bytes, three corners each (file units), in file order.
pub(crate) fn triangles(bytes: &[u8], name: &Path) -> Result<Vec<[Vec3; 3]>> {
    if let Some(n) = binary_count(bytes) {
        if n > MAX_TRIANGLES {
            return Err(err(
                name,
                format!("{n} triangles; at most {MAX_TRIANGLES} are read (decimate the mesh)"),
            ));
        }
        return Ok(binary(bytes, n));
    }
    if bytes.trim_ascii_start().starts_with(b"solid") {
        return ascii(bytes, name);
    }
    if bytes.len() < HEAD {
        return Err(err(
            name,
            format!(
                "not an STL file: {} bytes, neither ASCII (`solid …`) nor a binary STL (at least {HEAD} bytes)",
                bytes.len()
            ),
        ));
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as u64;
    Err(err(
        name,
        format!(
            "not a readable STL file: a binary STL of {n} triangles (its header's count) is {} bytes, this file is {} bytes (cut short, or not an STL)",
            HEAD as u64 + RECORD as u64 * n,
            bytes.len()
        ),
    ))
}

/// The triangle count of a binary STL whose length matches its header's count.
fn binary_count(bytes: &[u8]) -> Option<usize> {
    if bytes.len() < HEAD {
        return None;
    }
    let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
    (HEAD as u64 + RECORD as u64 * n as u64 == bytes.len() as u64).then_some(n)
}

/// The `n` records of a binary STL (its length checked against `n`, so within the file
/// budget).
fn binary(bytes: &[u8], n: usize) -> Vec<[Vec3; 3]> {
    let f =
        |at: usize| f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let corner = |at: usize| Vec3::new(f(at) as f64, f(at + 4) as f64, f(at + 8) as f64);
    (0..n)
        .map(|k| {
            let at = HEAD + k * RECORD + 12;
            [corner(at), corner(at + 12), corner(at + 24)]
        })
        .collect()
}

/// An ASCII STL, through stl_io (which wants `solid` and a space: a bare `solid` line is
/// given one).
fn ascii(bytes: &[u8], name: &Path) -> Result<Vec<[Vec3; 3]>> {
    let start = bytes.len() - bytes.trim_ascii_start().len();
    let body = &bytes[start..];
    let first_line = body.split(|&b| b == b'\n').next().unwrap_or(&[]);
    let patched;
    let body = if first_line.trim_ascii_end() == b"solid" {
        patched = [b"solid ".as_slice(), &body[5..]].concat();
        &patched[..]
    } else {
        body
    };
    let mut cursor = std::io::Cursor::new(body);
    let stl = stl_io::read_stl(&mut cursor)
        .map_err(|e| err(name, format!("not a readable ASCII STL file: {e}")))?;
    if stl.faces.len() > MAX_TRIANGLES {
        return Err(err(
            name,
            format!(
                "{} triangles; at most {MAX_TRIANGLES} are read (decimate the mesh)",
                stl.faces.len()
            ),
        ));
    }
    let v = |i: usize| {
        let p = stl.vertices[i];
        Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    };
    Ok(stl
        .faces
        .iter()
        .map(|f| [v(f.vertices[0]), v(f.vertices[1]), v(f.vertices[2])])
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A binary STL of `tris` with the 80-byte `header`.
    pub(crate) fn binary_stl(header: &[u8], tris: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
        for t in tris {
            b.extend_from_slice(&[0u8; 12]);
            for p in t {
                for c in p {
                    b.extend_from_slice(&c.to_le_bytes());
                }
            }
            b.extend_from_slice(&[0u8; 2]);
        }
        b
    }

    const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.5]];

    fn read(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>> {
        triangles(bytes, Path::new("t.stl"))
    }

    /// A binary file whose header begins with `solid` is read as binary, corner for corner.
    #[test]
    fn a_binary_file_with_a_solid_header_is_binary() {
        let b = binary_stl(b"solid part exported by a CAD system", &[TRI, TRI]);
        let t = read(&b).unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[1][2], Vec3::new(0.0, 2.0, 0.5));
    }

    /// ASCII files are read with or without a name after `solid`.
    #[test]
    fn ascii_files_with_and_without_a_name() {
        let facet = "facet normal 0 0 1\n outer loop\n  vertex 0 0 0\n  vertex 1 0 0\n  vertex 0 2 0.5\n endloop\nendfacet\n";
        for head in ["solid part\n", "solid\n", "  solid\r\n"] {
            let text = format!("{head}{facet}endsolid\n");
            let t = read(text.as_bytes()).unwrap_or_else(|e| panic!("{head:?}: {e}"));
            assert_eq!(
                t,
                vec![[Vec3::zeros(), Vec3::x(), Vec3::new(0.0, 2.0, 0.5)]]
            );
        }
    }

    /// A binary file cut short says how long it should be.
    #[test]
    fn a_short_binary_file_says_its_expected_length() {
        let mut b = binary_stl(b"x", &[TRI, TRI]);
        b.truncate(b.len() - 10);
        let e = read(&b).unwrap_err().to_string();
        assert!(
            e.contains("a binary STL of 2 triangles (its header's count) is 184 bytes, this file is 174 bytes"),
            "{e}"
        );
        let e = read(b"abc").unwrap_err().to_string();
        assert!(e.contains("not an STL file: 3 bytes"), "{e}");
    }

    /// A header claiming 4 billion triangles in a small file allocates nothing.
    #[test]
    fn a_huge_count_in_a_small_file_is_refused() {
        let mut b = binary_stl(b"x", &[TRI]);
        b[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = read(&b).unwrap_err().to_string();
        assert!(e.contains("4294967295 triangles"), "{e}");
    }
}
