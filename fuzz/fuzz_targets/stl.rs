//! The STL reader on arbitrary bytes: a mesh or an error, never a panic; a mesh it returns
//! is finite, within the coordinate limit, and indexes only its own vertices.
#![no_main]

use genu_core::geometry::mesh::{MeshUnit, TriMesh, MAX_COORDINATE};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = TriMesh::from_bytes(data, "stl", MeshUnit::Mm, Path::new("fuzz.stl")) {
        assert!(!m.faces.is_empty());
        for v in &m.vertices {
            assert!(v.iter().all(|c| c.is_finite() && c.abs() <= MAX_COORDINATE * 1e-3));
        }
        for f in &m.faces {
            assert!(f.iter().all(|&i| (i as usize) < m.vertices.len()));
        }
    }
});
