//! `genu check-mesh FILE`: what a mesh file is and what genu can use it for, before a model
//! uses it (genu_core::geometry::mesh_report).

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use genu_core::budget::{read_file, MAX_MESH_BYTES};
use genu_core::geometry::mesh::{MeshUnit, TriMesh};
use genu_core::geometry::mesh_report::{
    unit_for_extent, unit_name, unit_symbol, MeshReport, Verdict,
};
use std::path::PathBuf;

/// A mesh file's units.
#[derive(Copy, Clone, Debug, ValueEnum, PartialEq, Eq)]
pub(super) enum UnitArg {
    /// Millimetres (implant CAD's usual unit; a model's default).
    Mm,
    /// Metres.
    M,
}

#[derive(Args, Debug)]
pub(super) struct CheckMeshArgs {
    /// The mesh file (OBJ or STL).
    pub(super) file: PathBuf,
    /// The units the file is read in (a model's `mesh_unit`). Default: the unit its extent
    /// suggests for a knee part (20–600 mm across), else mm; the report says which.
    #[arg(long, value_enum)]
    pub(super) unit: Option<UnitArg>,
    /// The contact grid its facets are compared with (mm; a sampled contact's grid_mm).
    #[arg(long, default_value_t = 1.0)]
    pub(super) spacing_mm: f64,
}

/// Runs `genu check-mesh`: the report on stdout; exit 1 when genu would refuse the mesh.
pub(super) fn run(a: CheckMeshArgs) -> Result<()> {
    if !(a.spacing_mm > 0.0 && a.spacing_mm.is_finite()) {
        bail!(
            "--spacing-mm {}: expected a positive grid spacing in mm",
            a.spacing_mm
        );
    }
    let bytes = read_file(&a.file, MAX_MESH_BYTES, "mesh file")?;
    let ext = a
        .file
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let mesh = TriMesh::parse_file_units(&bytes, &ext, &a.file)?;
    let across = mesh.bounding_box().map_or(0.0, |(lo, hi)| (hi - lo).max());
    let guess = unit_for_extent(across);
    let (unit, how) = match (a.unit, guess) {
        (Some(UnitArg::Mm), _) => (MeshUnit::Mm, "given"),
        (Some(UnitArg::M), _) => (MeshUnit::M, "given"),
        (None, Some(g)) => (g, "guessed from its extent; --unit sets it"),
        (None, None) => (
            MeshUnit::Mm,
            "a model's default: its extent suggests neither; --unit sets it",
        ),
    };
    let r = MeshReport::of(&mesh, unit, a.spacing_mm);
    let mut report = text(&a.file.display().to_string(), unit, &r);
    let first = report.find('\n').map_or(report.len(), |i| i + 1);
    report.insert_str(
        first,
        &format!("  read in       {} ({how})\n", unit_name(unit)),
    );
    print!("{report}");
    if r.verdict == Verdict::Refused {
        bail!(
            "{}: genu would refuse this mesh (see above)",
            a.file.display()
        );
    }
    Ok(())
}

/// The report as a user reads it.
fn text(name: &str, unit: MeshUnit, r: &MeshReport) -> String {
    let u = unit_symbol(unit);
    let mut s = format!("{name}: {} vertices, {} triangles\n", r.vertices, r.faces);
    s += &format!(
        "  extent        {} × {} × {} {u}{}\n",
        sig(r.extent.x),
        sig(r.extent.y),
        sig(r.extent.z),
        match r.unit_guess {
            Some(g) => format!(" (as a knee part: {})", unit_name(g)),
            None => String::new(),
        }
    );
    s += &format!(
        "  edges         {} / {} / {} {u} (shortest / median / longest)\n",
        sig(r.edge_lengths[0]),
        sig(r.edge_lengths[1]),
        sig(r.edge_lengths[2])
    );
    s += &format!(
        "  boundary      {} edges in {} loops{}\n",
        r.boundary_edges,
        r.boundary_loops,
        if r.boundary_edges == 0 {
            " (closed)"
        } else {
            " (open)"
        }
    );
    s += &format!("  non-manifold  {} edges\n", r.non_manifold_edges);
    s += &format!("  wound against {} edges\n", r.inconsistent_edges);
    s += &format!("  degenerate    {} triangles\n", r.degenerate);
    s += &format!("  slivers       {} triangles\n", r.slivers);
    s += &format!("  volume        {:.6e} {u}³\n", r.volume);
    s += match r.verdict {
        Verdict::Closed => "verdict: closed and wound outward: usable for a body's mass properties, as a contact target and as a sampled surface\n",
        Verdict::OpenSurface => "verdict: an open, consistently wound surface: usable as a contact target (outward where its normals point) or a sampled surface; not for mass properties (give the body mass_kg, or visual = true)\n",
        Verdict::Refused => "verdict: refused\n",
    };
    for n in &r.notes {
        s += &format!("  - {n}\n");
    }
    s
}

/// `x` to four significant digits, without an exponent for everyday sizes.
fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.digits$}")
}
