//! `genu mesh` writes the committed meshes byte for byte, and they are valid closed meshes.

use std::path::Path;
use std::process::Command;

#[test]
fn genu_mesh_reproduces_the_committed_assets() {
    let dir = std::env::temp_dir().join(format!("genu-mesh-{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_genu"))
        .args(["mesh", "--out"])
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes");
    let mut count = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap();
        let fresh = std::fs::read(&path).unwrap();
        let shipped = std::fs::read(committed.join(name))
            .unwrap_or_else(|_| panic!("{name:?} is not committed"));
        assert!(fresh == shipped, "{name:?} differs from assets/meshes");
        count += 1;
    }
    assert_eq!(count, 6);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn committed_implant_meshes_are_closed() {
    use genu_core::geometry::mesh::{MeshUnit, TriMesh};
    for name in [
        "femoral_component.obj",
        "insert_medial.obj",
        "insert_lateral.obj",
    ] {
        let path = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/meshes")
            .join(name);
        let mesh = TriMesh::load(&path, MeshUnit::Mm).unwrap();
        mesh.check_closed(&path).unwrap();
    }
}
