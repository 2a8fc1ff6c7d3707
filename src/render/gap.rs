//! The gap between the femoral component and the insert, painted on the insert: per insert
//! vertex, its signed distance to the femoral component at a result row's pose (negative
//! inside the component: the contact's penetration), coloured crimson where in contact (the
//! patch) and from orange (just clear) through yellow and light blue to the insert's own
//! colour at [`GAP_MAX_MM`] and beyond.
//! Measured on the meshes drawn (the component's triangles, exactly: the nearest point of
//! every triangle within reach, by the distance query's hierarchy), per level of detail, so
//! the paint lies on the surface it colours; the same per-vertex paint carries a pressure map.

use super::lod::{recoloured, Coarse, PartTris};
use genu_core::geometry::mesh::TriMesh;
use genu_core::geometry::query::MeshSdf;
use genu_core::math::Vec3;
use genu_core::mech::Pose;
use std::sync::Arc;

/// The gap at and beyond which the insert shows its own colour (mm).
pub const GAP_MAX_MM: f64 = 2.0;

/// Where the insert is inside the component (the contact's penetration: its patch), its
/// colour (display-encoded): crimson, apart from every gap's.
pub const CONTACT_RGB: [f32; 3] = [0.62, 0.0, 0.22];

/// The paint's stops for a gap (mm, display-encoded colour): orange just clear, yellow at
/// 0.5 mm, light blue at 1 mm, then the insert's colour at [`GAP_MAX_MM`].
const STOPS: [(f64, [f32; 3]); 4] = [
    (0.0, [0.96, 0.45, 0.10]),
    (0.5, [0.98, 0.84, 0.28]),
    (1.0, [0.55, 0.76, 0.95]),
    (GAP_MAX_MM, super::scene::INSERT_RGB),
];

/// The colour of a signed gap (mm): [`CONTACT_RGB`] where negative (in contact), else
/// piecewise linear between the stops (orange at 0, yellow at 0.5, light blue at 1 mm), the
/// insert's own colour from [`GAP_MAX_MM`] on (and for no gap within reach: `INFINITY`).
pub fn gap_colour(gap_mm: f64) -> [f32; 3] {
    if gap_mm < 0.0 {
        return CONTACT_RGB;
    }
    let k = STOPS
        .iter()
        .position(|s| s.0 >= gap_mm)
        .unwrap_or(STOPS.len() - 1)
        .max(1);
    let ((x0, a), (x1, b)) = (STOPS[k - 1], STOPS[k]);
    let u = ((gap_mm - x0) / (x1 - x0)).clamp(0.0, 1.0) as f32;
    [0, 1, 2].map(|i| a[i] + u * (b[i] - a[i]))
}

/// A femoral component as the gap measures it: its distance query (in its body's frame, the
/// contacts' own: [`genu_core::model::placed_sdf`]) and where the assembly puts that frame
/// (world from body, m).
pub(crate) struct Component {
    pub sdf: Arc<MeshSdf>,
    pub world_from_sdf: Pose,
}

/// An insert as the gap paints it: the compartments it serves (each with which of its mesh's
/// vertices are its), its mesh, where the assembly puts it (world from part, m) and its
/// unpainted triangles.
pub(crate) struct Insert {
    pub halves: Vec<(String, Vec<bool>)>,
    pub mesh: Arc<TriMesh>,
    pub world_from_part: Pose,
    pub tris: Arc<PartTris>,
    /// The coarse level of detail `tris` was made with ([`super::lod::coarse_mesh`]).
    pub coarse: Arc<Coarse>,
}

/// One insert's gaps at a pose: per level of detail (the mesh's vertices, the coarse mesh's),
/// each vertex's signed distance to the nearest component (mm; `INFINITY` beyond
/// [`GAP_MAX_MM`]).
pub(crate) type Gaps = [Vec<f64>; 2];

/// An insert's gaps with the tibial group moved by `moved` (world from world, m) from the
/// assembly, the components where the assembly puts them.
pub(crate) fn gaps(insert: &Insert, moved: &Pose, components: &[Component]) -> Gaps {
    let place = moved.compose(&insert.world_from_part);
    let reach = GAP_MAX_MM * 1e-3;
    let measure = |verts: &[Vec3]| -> Vec<f64> {
        // per component: its frame from the insert's, and the last answer's face as a hint
        let mut hints: Vec<Option<u32>> = vec![None; components.len()];
        let frames: Vec<Pose> = components
            .iter()
            .map(|c| c.world_from_sdf.inverse().compose(&place))
            .collect();
        verts
            .iter()
            .map(|v| {
                let mut best = f64::INFINITY;
                for ((c, frame), hint) in components.iter().zip(&frames).zip(&mut hints) {
                    let p = frame.apply(v);
                    if let Some(q) = c.sdf.query(&p, reach, *hint, false) {
                        *hint = Some(q.face);
                        best = best.min(q.sd * 1e3);
                    }
                }
                best
            })
            .collect()
    };
    [measure(&insert.mesh.vertices), measure(&insert.coarse.0)]
}

/// The insert's triangles painted by its gaps (see [`gap_colour`]).
pub(crate) fn painted(insert: &Insert, gaps: &Gaps) -> PartTris {
    let colours = |g: &[f64]| g.iter().map(|&d| gap_colour(d)).collect::<Vec<_>>();
    recoloured(
        &insert.tris,
        [&insert.mesh.faces, &insert.coarse.1],
        [&colours(&gaps[0]), &colours(&gaps[1])],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paint is the contact's colour inside the component, runs through its stops from
    /// just clear, and is the insert's colour from 2 mm on and where nothing is within reach.
    #[test]
    fn the_paint_runs_from_contact_to_the_insert_colour() {
        assert_eq!(gap_colour(-0.05), CONTACT_RGB);
        assert_eq!(gap_colour(-1e-9), CONTACT_RGB);
        for (x, c) in STOPS {
            let got = gap_colour(x);
            for (g, w) in got.iter().zip(c) {
                assert!((g - w).abs() < 1e-6, "{x}: {got:?}");
            }
        }
        assert_eq!(gap_colour(2.5), super::super::scene::INSERT_RGB);
        assert_eq!(gap_colour(f64::INFINITY), super::super::scene::INSERT_RGB);
        // half-way between the first two stops
        let c = gap_colour(0.25);
        for (i, x) in c.iter().enumerate() {
            assert!((x - (STOPS[0].1[i] + STOPS[1].1[i]) / 2.0).abs() < 1e-6);
        }
    }
}
