//! A mesh file's report for a user about to use it (`genu check-mesh`): size and the unit its
//! extent suggests, whether it is closed, its boundary loops, non-manifold and inconsistently
//! wound edges, degenerate and sliver triangles, orientation, and its facets against a
//! contact's grid — and a verdict on what it can be used for.

use super::mesh::{MeshUnit, TriMesh};
use crate::math::Vec3;
use std::collections::HashMap;

/// A triangle is a sliver when its longest edge is this many times its height on that edge.
pub const SLIVER_RATIO: f64 = 100.0;

/// What a mesh can be used as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Closed and consistently wound outward: a body's mass properties, a contact target, a
    /// sampled surface.
    Closed,
    /// Open but consistently wound: a contact target (its outward side where its normals
    /// point) or a sampled surface, not mass properties.
    OpenSurface,
    /// Not usable: the reasons say why.
    Refused,
}

/// The report.
#[derive(Debug, Clone)]
pub struct MeshReport {
    /// Vertices and triangles (after exact duplicates are merged, as genu reads it).
    pub vertices: usize,
    /// Triangles.
    pub faces: usize,
    /// The bounding box's size in the file's units.
    pub extent: Vec3,
    /// The unit the extent suggests for a knee implant or bone (20–600 mm across: a
    /// component to a whole femur), if any.
    pub unit_guess: Option<MeshUnit>,
    /// Edges with one face (boundary), and the loops they form.
    pub boundary_edges: usize,
    /// Closed loops of boundary edges.
    pub boundary_loops: usize,
    /// Edges with more than two faces.
    pub non_manifold_edges: usize,
    /// Edges two faces use in the same direction (neighbours wound against each other).
    pub inconsistent_edges: usize,
    /// Triangles of zero area (to rounding: twice the area below 1e-14 of the size squared).
    pub degenerate: usize,
    /// Triangles thinner than [`SLIVER_RATIO`].
    pub slivers: usize,
    /// The enclosed volume (file units³; meaningful when closed): negative when wound
    /// inwards.
    pub volume: f64,
    /// Edge lengths (file units): smallest, median, largest.
    pub edge_lengths: [f64; 3],
    /// What the mesh can be used as.
    pub verdict: Verdict,
    /// Why it is refused, or what to watch (each a sentence).
    pub notes: Vec<String>,
}

impl MeshReport {
    /// Reports on `mesh` (in its file's units, as parsed), read as `unit`, for a contact
    /// whose sampled grid is `spacing_mm`.
    pub fn of(mesh: &TriMesh, unit: MeshUnit, spacing_mm: f64) -> MeshReport {
        let (lo, hi) = mesh
            .bounding_box()
            .unwrap_or((Vec3::zeros(), Vec3::zeros()));
        let extent = hi - lo;
        let size = extent.norm();
        let across = extent.max();
        let unit_guess = unit_for_extent(across);
        // undirected edges: their faces, and how many use each direction
        let mut edges: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
        let mut lengths = Vec::with_capacity(3 * mesh.faces.len());
        let (mut degenerate, mut slivers) = (0, 0);
        for (i, f) in mesh.faces.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (f[k], f[(k + 1) % 3]);
                let e = edges.entry((a.min(b), a.max(b))).or_default();
                if a < b {
                    e.0 += 1;
                } else {
                    e.1 += 1;
                }
            }
            let [a, b, c] = mesh.tri(i);
            let l = [(b - a).norm(), (c - b).norm(), (a - c).norm()];
            lengths.extend_from_slice(&l);
            let twice_area = (b - a).cross(&(c - a)).norm();
            let longest = l.iter().copied().fold(0.0, f64::max);
            if twice_area <= 1e-14 * size * size {
                degenerate += 1;
            } else if longest * longest > SLIVER_RATIO * twice_area {
                slivers += 1;
            }
        }
        let (mut boundary_edges, mut non_manifold_edges, mut inconsistent_edges) = (0, 0, 0);
        // boundary edges by vertex, to count their loops
        let mut boundary_next: HashMap<u32, Vec<u32>> = HashMap::new();
        for (&(a, b), &(up, down)) in &edges {
            match up + down {
                1 => {
                    boundary_edges += 1;
                    boundary_next.entry(a).or_default().push(b);
                    boundary_next.entry(b).or_default().push(a);
                }
                2 if up == 1 => {}
                2 => inconsistent_edges += 1,
                _ => non_manifold_edges += 1,
            }
        }
        // loops: connected groups of boundary edges
        let mut seen: HashMap<u32, bool> = HashMap::new();
        let mut boundary_loops = 0;
        let mut starts: Vec<u32> = boundary_next.keys().copied().collect();
        starts.sort_unstable();
        for s in starts {
            if seen.contains_key(&s) {
                continue;
            }
            boundary_loops += 1;
            let mut stack = vec![s];
            while let Some(v) = stack.pop() {
                if seen.insert(v, true).is_some() {
                    continue;
                }
                stack.extend(boundary_next[&v].iter().copied());
            }
        }
        lengths.sort_by(f64::total_cmp);
        let edge_lengths = if lengths.is_empty() {
            [0.0; 3]
        } else {
            [
                lengths[0],
                lengths[lengths.len() / 2],
                lengths[lengths.len() - 1],
            ]
        };
        let volume = mesh.signed_volume();
        let mut notes = Vec::new();
        let mut refused = false;
        if mesh.faces.is_empty() {
            notes.push("it has no triangles".into());
            refused = true;
        }
        if degenerate > 0 {
            notes.push(format!(
                "{degenerate} triangles have no area (their corners are in a line): genu refuses the mesh; remove them (most mesh tools call this 'degenerate faces')"
            ));
            refused = true;
        }
        if inconsistent_edges > 0 {
            notes.push(format!(
                "{inconsistent_edges} edges are used twice in the same direction: neighbouring triangles are wound against each other, so inside and outside are not defined; genu refuses the mesh; re-orient its faces consistently"
            ));
            refused = true;
        }
        if non_manifold_edges > 0 {
            notes.push(format!(
                "{non_manifold_edges} edges belong to more than two triangles (non-manifold): genu refuses the mesh; split or repair those edges"
            ));
            refused = true;
        }
        let closed = boundary_edges == 0 && !refused;
        if closed && volume <= 0.0 {
            notes.push("it encloses a non-positive volume: its triangles face inwards; flip every face's winding".into());
            refused = true;
        }
        if slivers > 0 {
            notes.push(format!(
                "{slivers} triangles are slivers (longest edge over {SLIVER_RATIO:.0} times their height on it); genu's distance queries are exact on them, but a sampled grid finer than their width is not resolved"
            ));
        }
        let to_mm = 1.0 / unit.to_m() * 1e-3;
        let facet_mm = edge_lengths[1] / to_mm;
        if !refused && facet_mm > 2.0 * spacing_mm {
            notes.push(format!(
                "its median edge is {facet_mm:.2} mm, over twice the contact grid ({spacing_mm} mm): the contact follows the facets (a coarse mesh's smooth distance can differ from the surface by its facets' sagitta, s²/8R)"
            ));
        }
        if let Some(g) = unit_guess {
            if g != unit {
                // as a model refuses it at load: every length a thousandfold off
                notes.push(format!(
                    "it is {across:.3} units across: as a knee part that reads as {}, not {}; genu refuses it read in {} (a thousandfold off); give the body mesh_unit = \"{}\"",
                    unit_name(g),
                    unit_name(unit),
                    unit_name(unit),
                    unit_symbol(g)
                ));
                refused = true;
            }
        } else {
            notes.push(format!(
                "it is {across:.3e} units across, neither a knee part in mm (20–600) nor in metres (0.02–0.6): check its units"
            ));
        }
        let verdict = if refused {
            Verdict::Refused
        } else if closed {
            Verdict::Closed
        } else {
            Verdict::OpenSurface
        };
        MeshReport {
            vertices: mesh.vertices.len(),
            faces: mesh.faces.len(),
            extent,
            unit_guess,
            boundary_edges,
            boundary_loops,
            non_manifold_edges,
            inconsistent_edges,
            degenerate,
            slivers,
            volume,
            edge_lengths,
            verdict,
            notes,
        }
    }
}

/// The unit in which a mesh `across` file units wide (its bounding box's largest side) is
/// the size of a knee part — 20–600 mm, a component to a whole femur — if either.
pub fn unit_for_extent(across: f64) -> Option<MeshUnit> {
    if (20.0..=600.0).contains(&across) {
        Some(MeshUnit::Mm)
    } else if (0.02..=0.6).contains(&across) {
        Some(MeshUnit::M)
    } else {
        None
    }
}

/// A unit's symbol after numbers and in model files: `mm`, `m`.
pub fn unit_symbol(u: MeshUnit) -> &'static str {
    match u {
        MeshUnit::Mm => "mm",
        MeshUnit::M => "m",
    }
}

/// A unit's name in messages.
pub fn unit_name(u: MeshUnit) -> &'static str {
    match u {
        MeshUnit::Mm => "mm",
        MeshUnit::M => "metres",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::primitives::box_mesh;

    /// A closed box in mm is closed and usable; open it and it is an open surface with one
    /// boundary loop; wind a face against its neighbours and it is refused.
    #[test]
    fn closed_open_and_inconsistent_meshes() {
        let closed = box_mesh(Vec3::new(40.0, 20.0, 30.0));
        let r = MeshReport::of(&closed, MeshUnit::Mm, 1.0);
        assert_eq!(r.verdict, Verdict::Closed, "{:?}", r.notes);
        assert_eq!((r.boundary_edges, r.boundary_loops), (0, 0));
        assert!((r.volume - 40.0 * 20.0 * 30.0).abs() < 1e-9);
        assert_eq!(r.unit_guess, Some(MeshUnit::Mm));
        let mut open = closed.clone();
        open.faces.remove(0);
        let r = MeshReport::of(&open, MeshUnit::Mm, 1.0);
        assert_eq!(r.verdict, Verdict::OpenSurface);
        assert_eq!((r.boundary_edges, r.boundary_loops), (3, 1));
        let mut flipped = closed.clone();
        flipped.faces[0].swap(1, 2);
        let r = MeshReport::of(&flipped, MeshUnit::Mm, 1.0);
        assert_eq!(r.verdict, Verdict::Refused);
        assert_eq!(r.inconsistent_edges, 3);
        // inside out
        let mut inverted = closed;
        for f in &mut inverted.faces {
            f.swap(1, 2);
        }
        let r = MeshReport::of(&inverted, MeshUnit::Mm, 1.0);
        assert_eq!(r.verdict, Verdict::Refused);
        assert!(
            r.notes.iter().any(|n| n.contains("face inwards")),
            "{:?}",
            r.notes
        );
    }

    /// A mesh read in another unit than its extent suggests is refused with the unit to give
    /// (as a model refuses it at load); slivers and degenerate triangles are counted.
    #[test]
    fn units_slivers_and_degenerate_triangles() {
        let metres = box_mesh(Vec3::new(0.04, 0.02, 0.03));
        let r = MeshReport::of(&metres, MeshUnit::Mm, 1.0);
        assert_eq!(r.unit_guess, Some(MeshUnit::M));
        assert!(
            r.notes
                .iter()
                .any(|n| n.contains("reads as metres, not mm")),
            "{:?}",
            r.notes
        );
        assert_eq!(r.verdict, Verdict::Refused);
        assert_eq!(
            MeshReport::of(&metres, MeshUnit::M, 1.0).verdict,
            Verdict::Closed
        );
        let m = TriMesh {
            vertices: vec![
                Vec3::zeros(),
                Vec3::new(50.0, 0.0, 0.0),
                Vec3::new(25.0, 0.1, 0.0),
                Vec3::new(25.0, 0.0, 0.0),
                Vec3::new(0.0, 30.0, 0.0),
            ],
            faces: vec![[0, 1, 2], [0, 3, 1], [0, 1, 4]],
        };
        let r = MeshReport::of(&m, MeshUnit::Mm, 1.0);
        assert_eq!((r.slivers, r.degenerate), (1, 1));
        assert_eq!(r.verdict, Verdict::Refused);
    }
}
