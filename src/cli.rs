//! Command line: `genu mesh` (the app and the simulation commands come with the next
//! issues).

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use genu_core::geometry::implant::{femur_bone, tibia_bone, ImplantParams, Side};
use genu_core::geometry::mesh::TriMesh;
use std::path::{Path, PathBuf};

/// genu — multibody simulation of prosthetic and anatomical knees.
#[derive(Parser, Debug)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Write the generated TKA implant and bone meshes (OBJ, millimetres) to a folder.
    /// The output is byte-for-byte reproducible.
    Mesh {
        /// Output folder.
        #[arg(long, default_value = "assets/meshes")]
        out: PathBuf,
    },
}

/// Parses the command line and runs it.
pub fn run() -> Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Some(Command::Mesh { out }) => write_meshes(&out),
        None => bail!("the planning app is not built yet; run `genu mesh` or `genu --help`"),
    }
}

/// Every generated mesh with its file name.
pub fn generated_meshes() -> Vec<(&'static str, TriMesh)> {
    let p = ImplantParams::default();
    vec![
        ("femoral_component.obj", p.femoral_component()),
        ("insert_medial.obj", p.insert_half(Side::Medial)),
        ("insert_lateral.obj", p.insert_half(Side::Lateral)),
        ("tibial_tray.obj", p.tray()),
        ("femur.obj", femur_bone(&p)),
        ("tibia.obj", tibia_bone(&p)),
    ]
}

fn write_meshes(out: &Path) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    for (name, mesh) in generated_meshes() {
        let path = out.join(name);
        let header = format!(
            "genu {} generated mesh: {name}\nunits: mm; frames: see genu_core::geometry::implant",
            env!("CARGO_PKG_VERSION")
        );
        let text = mesh.to_obj_mm(&header);
        let tmp = path.with_extension("obj.tmp");
        std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
        eprintln!("wrote {} ({} vertices, {} triangles)", path.display(), mesh.vertices.len(), mesh.faces.len());
    }
    Ok(())
}
