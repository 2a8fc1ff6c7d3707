//! `genu mesh`: the generated implant and bone meshes as OBJ files (mm), byte for byte
//! reproducible.

use crate::output::write_atomic;
use anyhow::Result;
use genu_core::geometry::bone::{femur_bone, tibia_bone};
use genu_core::geometry::implant::{ImplantParams, Side};
use genu_core::geometry::mesh::TriMesh;
use std::path::Path;

/// Every generated mesh with its file name.
pub fn generated_meshes() -> Vec<(&'static str, TriMesh)> {
    let p = ImplantParams::default();
    let coarse = ImplantParams::mesh_model();
    let (uc, mp) = (ImplantParams::squat("uc"), ImplantParams::squat("mp"));
    vec![
        ("femoral_component.obj", p.femoral_component()),
        ("insert_medial.obj", p.insert_half(Side::Medial)),
        ("insert_lateral.obj", p.insert_half(Side::Lateral)),
        ("tibial_tray.obj", p.tray()),
        ("femur.obj", femur_bone(&p)),
        ("tibia.obj", tibia_bone(&p)),
        ("femoral_condyles_fan.obj", fan_closed_condyles(&coarse)),
        (
            "insert_medial_surface.obj",
            coarse.insert_surface(Side::Medial),
        ),
        (
            "insert_lateral_surface.obj",
            coarse.insert_surface(Side::Lateral),
        ),
        // the squat's inserts, scaled ×1.21, 4 mm² elements (ImplantParams::squat)
        ("squat_insert_uc_medial.obj", uc.insert_half(Side::Medial)),
        ("squat_insert_uc_lateral.obj", uc.insert_half(Side::Lateral)),
        ("squat_insert_mp_medial.obj", mp.insert_half(Side::Medial)),
        ("squat_insert_mp_lateral.obj", mp.insert_half(Side::Lateral)),
    ]
}

/// Both condyles of the mesh contacts' model's implant, each closed by a fan, as one mesh (two shells).
fn fan_closed_condyles(p: &ImplantParams) -> TriMesh {
    let mut m = p.fan_closed_condyle(Side::Medial);
    m.append(&p.fan_closed_condyle(Side::Lateral));
    m
}

/// Runs `genu mesh`: every generated mesh as OBJ (mm) into `out`.
pub(super) fn write(out: &Path) -> Result<()> {
    for (name, mesh) in generated_meshes() {
        let path = out.join(name);
        let header = format!(
            "genu {} generated mesh: {name}\nunits: mm; frames: see genu_core::geometry::implant",
            env!("CARGO_PKG_VERSION")
        );
        write_atomic(&path, mesh.to_obj_mm(&header).as_bytes())?;
        eprintln!(
            "wrote {} ({} vertices, {} triangles)",
            path.display(),
            mesh.vertices.len(),
            mesh.faces.len()
        );
    }
    Ok(())
}
