//! The OBJ reader on arbitrary bytes: a mesh or an error, never a panic (tobj's index
//! arithmetic included); a mesh it returns is finite and indexes only its own vertices.
#![no_main]

use genu_core::geometry::mesh::{MeshUnit, TriMesh};
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = TriMesh::from_bytes(data, "obj", MeshUnit::M, Path::new("fuzz.obj")) {
        assert!(!m.faces.is_empty());
        for v in &m.vertices {
            assert!(v.iter().all(|c| c.is_finite()));
        }
        for f in &m.faces {
            assert!(f.iter().all(|&i| (i as usize) < m.vertices.len()));
        }
    }
});
