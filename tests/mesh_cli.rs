//! `genu mesh` writes the committed meshes byte for byte, and they are valid meshes.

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
    assert_eq!(count, 13);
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

/// `genu check-mesh` on the shipped component (closed, mm), on the tray written in metres
/// (its unit guessed from the extent, and refused read as mm, exit 1, as a model refuses it),
/// on an open surface, and on one with a face wound against its neighbours (refused, exit 1).
#[test]
fn check_mesh_reports_what_a_mesh_can_be_used_for() {
    let dir = std::env::temp_dir().join(format!("genu-check-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let check = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_genu"))
            .arg("check-mesh")
            .args(args)
            .output()
            .unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/meshes");
    let component = assets.join("femoral_component.obj");
    let (code, out, _) = check(&[component.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("35832 triangles"), "{out}");
    assert!(out.contains("0 edges in 0 loops (closed)"), "{out}");
    assert!(out.contains("verdict: closed and wound outward"), "{out}");
    // the tray in metres, read as mm
    let tray = std::fs::read_to_string(assets.join("tibial_tray.obj")).unwrap();
    let metres: String = tray
        .lines()
        .map(|l| match l.strip_prefix("v ") {
            Some(v) => {
                let c: Vec<f64> = v.split_whitespace().map(|x| x.parse().unwrap()).collect();
                format!("v {} {} {}\n", c[0] / 1e3, c[1] / 1e3, c[2] / 1e3)
            }
            None => format!("{l}\n"),
        })
        .collect();
    let m = dir.join("tray_m.obj");
    std::fs::write(&m, &metres).unwrap();
    // without --unit the extent decides, and the report says so
    let (code, out, _) = check(&[m.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{out}");
    assert!(
        out.contains("read in       metres (guessed from its extent; --unit sets it)"),
        "{out}"
    );
    let (code, out, _) = check(&[component.to_str().unwrap()]);
    assert!(
        code == Some(0) && out.contains("read in       mm (guessed from its extent"),
        "{out}"
    );
    // read as mm it is refused, as a model refuses it
    let (code, out, err) = check(&[m.to_str().unwrap(), "--unit", "mm"]);
    assert_eq!(code, Some(1), "{out}");
    assert!(
        out.contains("as a knee part that reads as metres, not mm; genu refuses it read in mm")
            && out.contains("give the body mesh_unit = \"m\"")
            && out.contains("verdict: refused"),
        "{out}"
    );
    assert!(err.contains("genu would refuse this mesh"), "{err}");
    // open: the first face removed
    let mut lines: Vec<&str> = tray.lines().collect();
    let first_face = lines.iter().position(|l| l.starts_with("f ")).unwrap();
    let removed = lines.remove(first_face);
    let open = dir.join("open.obj");
    std::fs::write(&open, lines.join("\n")).unwrap();
    let (code, out, _) = check(&[open.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{out}");
    assert!(out.contains("3 edges in 1 loops (open)"), "{out}");
    assert!(
        out.contains("verdict: an open, consistently wound surface"),
        "{out}"
    );
    // the removed face put back wound the other way
    let idx: Vec<&str> = removed.split_whitespace().skip(1).collect();
    lines.insert(first_face, "");
    let flipped_face = format!("f {} {} {}", idx[0], idx[2], idx[1]);
    lines[first_face] = &flipped_face;
    let flipped = dir.join("flipped.obj");
    std::fs::write(&flipped, lines.join("\n")).unwrap();
    let (code, out, err) = check(&[flipped.to_str().unwrap()]);
    assert_eq!(code, Some(1), "{out}");
    assert!(out.contains("wound against 3 edges"), "{out}");
    assert!(out.contains("verdict: refused"), "{out}");
    assert!(err.contains("genu would refuse this mesh"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}
