//! A model text's contacts moved to another geometry or law, text to text (the spans of the
//! result point into the result): the shipped model on the sampled geometry or on the elastic
//! foundation, for comparisons, tests and benchmarks; and a model written to files whose
//! quasi-static flexion stalls, for the tests of what a stall does.

use crate::geometry::implant::{ImplantParams, Side};
use std::path::{Path, PathBuf};

/// The text with its contacts' `geometry = "analytic"` (the built-in implant in closed form)
/// set to `geometry` (`"sampled"`: the insert's grid against the component's mesh); `None`
/// if no contact has the analytic geometry.
pub fn with_geometry(text: &str, geometry: &str) -> Option<String> {
    let analytic = "geometry = \"analytic\"";
    text.contains(analytic)
        .then(|| text.replace(analytic, &format!("geometry = \"{geometry}\"")))
}

/// The text with its Hertz contacts on the elastic-foundation law (E 648 MPa, ν 0.46,
/// h 10 mm: thesis Table 9; the sampled body's upward faces as elements against the target's
/// mesh): their `geometry`, `stiffness_n_per_mm_e` and `exponent` lines dropped, and their
/// damping per element 47 N·s/mm (the thesis's 375 N·s/mm for 4 mm² elements, scaled to the
/// built-in insert's 0.5 mm² faces). `None` if no contact has the Hertz law.
pub fn on_foundation(text: &str) -> Option<String> {
    let hertz = "law = \"hertz\"";
    text.contains(hertz).then(|| {
        text.replace(
            hertz,
            "law = \"foundation\"\nmodulus_mpa = 648\npoisson = 0.46\nlayer_thickness_mm = 10",
        )
        .lines()
        .filter(|l| {
            !l.starts_with("geometry = \"analytic\"")
                && !l.starts_with("stiffness_n_per_mm_e =")
                && !l.starts_with("exponent =")
        })
        .map(|l| match l.starts_with("max_damping_ns_per_mm =") {
            true => "max_damping_ns_per_mm = 47.0\n".to_string(),
            false => format!("{l}\n"),
        })
        .collect()
    })
}

/// The implant variation (varus, slope, thickness; deg, deg, mm) at which the quasi-static
/// flexion of [`write_coarse_hertz`]'s model stalls, and the angle it stalls at (deg).
pub const COARSE_HERTZ_STALL: ([f64; 3], f64) = ([0.0, -6.0, 0.0], 108.0);

/// Writes into `dir` a model that the quasi-static solver cannot flex all the way and the
/// dynamic one can, for the tests of what a stall does: the mesh contacts' model
/// (`tka_meshes.toml`) on coarse fan-closed condyles ([`ImplantParams::coarse`]: 6° profile
/// steps, 12 coronal segments, sharp edges, the arc to 120°) under the sampled Hertz law
/// (72 800 N/mm^2.5, e 2.5), as `coarse_hertz.toml` with its three meshes. The law puts a
/// compartment's force at one point along one normal; with 6° anterior slope
/// ([`COARSE_HERTZ_STALL`]) that point reaches the condyle's last facets and Newton stalls at
/// 108°. Returns the model file's path.
pub fn write_coarse_hertz(dir: &Path) -> std::io::Result<PathBuf> {
    let text = include_str!("../../../../assets/models/tka_meshes.toml").replace(
        "law = \"foundation\"\nmodulus_mpa = 648\npoisson = 0.46\nlayer_thickness_mm = 10",
        "law = \"hertz\"\nstiffness_n_per_mm_e = 72800\nexponent = 2.5",
    );
    write_coarse(dir, &text, "coarse_hertz.toml")
}

/// Writes into `dir` the mesh contacts' model (`tka_meshes.toml`, the elastic foundation) on
/// the coarse fan-closed condyles of [`write_coarse_hertz`] (1 452 triangles, ≈ 730 a
/// condyle: the size of a coarse CAD export), as `coarse_foundation.toml` with its three
/// meshes. Returns the model file's path.
pub fn write_coarse_foundation(dir: &Path) -> std::io::Result<PathBuf> {
    let text = include_str!("../../../../assets/models/tka_meshes.toml");
    write_coarse(dir, text, "coarse_foundation.toml")
}

/// The coarse condyles' and the insert surfaces' meshes into `dir`, and `text` (the mesh
/// contacts' model) as `name` with its mesh paths pointing at them.
fn write_coarse(dir: &Path, text: &str, name: &str) -> std::io::Result<PathBuf> {
    let p = ImplantParams::coarse();
    let mut condyles = p.fan_closed_condyle(Side::Medial);
    condyles.append(&p.fan_closed_condyle(Side::Lateral));
    for (name, mesh) in [
        ("femoral_condyles_fan.obj", condyles),
        ("insert_medial_surface.obj", p.insert_surface(Side::Medial)),
        (
            "insert_lateral_surface.obj",
            p.insert_surface(Side::Lateral),
        ),
    ] {
        std::fs::write(dir.join(name), mesh.to_obj_mm(name))?;
    }
    let path = dir.join(name);
    std::fs::write(&path, text.replace("\"../meshes/", "\""))?;
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped model on either variant loads; a text without such contacts gives `None`.
    #[test]
    fn the_shipped_model_loads_on_each_variant() {
        let shipped = include_str!("../../../../assets/models/tka_balancing.toml");
        let base = std::path::Path::new(".");
        for text in [
            with_geometry(shipped, "sampled").unwrap(),
            on_foundation(shipped).unwrap(),
        ] {
            crate::model::Model::from_str(&text, "tka.toml", base).unwrap();
        }
        assert!(on_foundation("[model]\n").is_none() && with_geometry("", "x").is_none());
    }

    /// The stalling model's files load, its contacts on the Hertz law.
    #[test]
    fn the_coarse_hertz_model_loads() {
        let dir = std::env::temp_dir().join(format!("genu-coarse-hertz-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = write_coarse_hertz(&dir).unwrap();
        let model = crate::model::Model::load(&path);
        let _ = std::fs::remove_dir_all(&dir);
        let text = model.unwrap().text;
        assert_eq!(text.matches("law = \"hertz\"").count(), 2);
        assert!(!text.contains("../meshes/"));
    }
}
