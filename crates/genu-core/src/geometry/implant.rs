//! Parametric medium-size TKA implant and simple bone shapes (a LEFT knee).
//!
//! Frames (ISB-like, millimetres in the documentation, metres in the meshes):
//! * **femur frame**: origin on the flexion axis at the centre of the posterior condylar arcs,
//!   midway between the condyles; x anterior, y proximal, z to the right, which for a left
//!   knee is **medial**.
//! * **tibia frame**: origin at the centre of the tray's top surface; x anterior, y proximal
//!   (the tibial long axis), z to the right (medial).
//!
//! Femoral component (each condyle): sagittal profile of two tangent arcs — distal radius
//! `distal_radius` from `anterior_angle` (before 0°, the distal point) to `transition_angle`,
//! then posterior radius `posterior_radius` up to `posterior_angle` — swept by a coronal arc of
//! radius `coronal_radius` of width `condyle_width`, condyle centres `condyle_spacing` apart; a
//! closed shell `thickness` thick. Beside the arc each condyle's edges are rounded (radius
//! `edge_radius`, tangent to the arc, out to where the surface normal is `edge_end_angle` from
//! the profile's), as real components are: a sharp edge (53° between the arc and the side
//! wall) loaded by the insert's flank made the contact force jump there. The angle φ along the
//! profile is also the flexion angle at which that point touches a flat tibia.
//!
//! Insert (each half, split at the sagittal midplane): a height field over the tray of
//! minimum thickness `insert_thickness` at the dwell point (x = 0, z = ± spacing/2); the
//! articular dish has sagittal radius `insert_sagittal_radius` and coronal radius
//! `insert_coronal_radius` within `dish_half_width` of the condyle centre, continued by tangent
//! lines (C¹) out to the midline and the rim. Conformity: coronal R_f/R_i, sagittal R_f/R_i,
//! reported by [`ImplantParams::conformity`].

use crate::geometry::insert_design::InsertDesign;
use crate::geometry::mesh::TriMesh;
use crate::geometry::primitives::{box_mesh, cylinder_mesh};
use crate::math::{Mat3, Vec3};

/// The squat's femoral component and inserts scaled to the patient (thesis §3.3; its tray
/// ×1.14 in the tray's plane).
pub const SQUAT_SCALE: f64 = 1.21;

/// Dimensions of the generated implant (mm and degrees).
#[derive(Debug, Clone, PartialEq)]
pub struct ImplantParams {
    /// Distal sagittal radius of the femoral condyles (mm).
    pub distal_radius: f64,
    /// Posterior sagittal radius (mm).
    pub posterior_radius: f64,
    /// Profile angle where the distal arc hands over to the posterior arc (deg).
    pub transition_angle: f64,
    /// Profile angle where the condyle starts anteriorly (negative, deg).
    pub anterior_angle: f64,
    /// Profile angle where the posterior condyle ends (deg).
    pub posterior_angle: f64,
    /// Coronal radius of the condyles (mm).
    pub coronal_radius: f64,
    /// Width of each condyle's articular surface (mm).
    pub condyle_width: f64,
    /// Distance between the condyle centres (mm).
    pub condyle_spacing: f64,
    /// Shell thickness of the femoral component (mm).
    pub thickness: f64,
    /// Insert thickness at the dwell point (mm).
    pub insert_thickness: f64,
    /// Insert sagittal dish radius (mm).
    pub insert_sagittal_radius: f64,
    /// Insert coronal dish radius (mm).
    pub insert_coronal_radius: f64,
    /// Half-width of the circular part of the coronal dish (mm).
    pub dish_half_width: f64,
    /// Insert AP depth (mm).
    pub insert_ap: f64,
    /// Insert (and tray) ML width (mm).
    pub insert_ml: f64,
    /// Tray plate thickness (mm).
    pub tray_thickness: f64,
    /// Mesh spacing of the insert's articular grid (mm).
    pub insert_grid: f64,
    /// Angular step along the condyle profile (deg).
    pub profile_step_deg: f64,
    /// Number of segments across each condyle's coronal arc.
    pub coronal_segments: usize,
    /// Radius of the rounded edges beside each condyle's articular arc (mm; 0: sharp).
    pub edge_radius: f64,
    /// Where the rounded edge ends: its normal's angle from the profile normal (deg); the
    /// side wall meets it there at a crease of 90° minus this.
    pub edge_end_angle: f64,
    /// Segments of each rounded edge.
    pub edge_segments: usize,
    /// The insert's design (`None`: the standard dish of `insert_sagittal_radius`,
    /// `insert_coronal_radius` and `dish_half_width`; see [`crate::geometry::insert_design`]).
    pub insert_design: Option<InsertDesign>,
}

impl Default for ImplantParams {
    fn default() -> Self {
        ImplantParams {
            distal_radius: 42.0,
            posterior_radius: 22.0,
            transition_angle: 15.0,
            anterior_angle: -40.0,
            posterior_angle: 150.0,
            coronal_radius: 20.0,
            condyle_width: 24.0,
            condyle_spacing: 44.0,
            thickness: 8.0,
            insert_thickness: 10.0,
            insert_sagittal_radius: 60.0,
            insert_coronal_radius: 24.0,
            dish_half_width: 12.0,
            insert_ap: 46.0,
            insert_ml: 70.0,
            tray_thickness: 4.0,
            insert_grid: 1.0,
            profile_step_deg: 1.5,
            coronal_segments: 24,
            edge_radius: 5.0,
            edge_end_angle: 58.0,
            edge_segments: 5,
            insert_design: None,
        }
    }
}

/// Which insert half.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Medial (+z for the left knee).
    Medial,
    /// Lateral (−z).
    Lateral,
}

impl Side {
    /// +1 for medial, −1 for lateral (the z sign of a left knee).
    pub fn sign(self) -> f64 {
        match self {
            Side::Medial => 1.0,
            Side::Lateral => -1.0,
        }
    }
}

impl ImplantParams {
    /// The same implant with every length multiplied by `f` (a size scaled to the patient; the
    /// mesh resolution follows: the grid spacing scales, the angular steps and segment
    /// counts stay).
    pub fn scaled(&self, f: f64) -> ImplantParams {
        ImplantParams {
            distal_radius: self.distal_radius * f,
            posterior_radius: self.posterior_radius * f,
            coronal_radius: self.coronal_radius * f,
            condyle_width: self.condyle_width * f,
            condyle_spacing: self.condyle_spacing * f,
            thickness: self.thickness * f,
            insert_thickness: self.insert_thickness * f,
            insert_sagittal_radius: self.insert_sagittal_radius * f,
            insert_coronal_radius: self.insert_coronal_radius * f,
            dish_half_width: self.dish_half_width * f,
            insert_ap: self.insert_ap * f,
            insert_ml: self.insert_ml * f,
            tray_thickness: self.tray_thickness * f,
            insert_grid: self.insert_grid * f,
            edge_radius: self.edge_radius * f,
            insert_design: self.insert_design.as_ref().map(|d| d.scaled(f)),
            ..self.clone()
        }
    }

    /// Centre of the distal arc in the femur frame (mm).
    pub fn distal_centre(&self) -> (f64, f64) {
        let t = self.transition_angle.to_radians();
        let d = self.distal_radius - self.posterior_radius;
        (d * t.sin(), d * t.cos())
    }

    /// Sagittal profile point (x, y) and outward normal at profile angle φ (deg), in the
    /// femur frame (mm).
    pub fn profile(&self, phi_deg: f64) -> ((f64, f64), (f64, f64)) {
        let p = phi_deg.to_radians();
        let n = (-p.sin(), -p.cos());
        let (c, r) = if phi_deg <= self.transition_angle {
            (self.distal_centre(), self.distal_radius)
        } else {
            ((0.0, 0.0), self.posterior_radius)
        };
        ((c.0 + r * n.0, c.1 + r * n.1), n)
    }

    /// Coronal and sagittal (distal) conformity ratios R_femur / R_insert.
    pub fn conformity(&self) -> (f64, f64) {
        (
            self.coronal_radius / self.insert_coronal_radius,
            self.distal_radius / self.insert_sagittal_radius,
        )
    }

    /// Height of the insert's articular surface above the tray (mm) at tibia (x, z), in the
    /// compartment of z's sign (+0 medial, −0 lateral).
    pub fn insert_height(&self, x: f64, z: f64) -> f64 {
        let side = if z.is_sign_negative() {
            Side::Lateral
        } else {
            Side::Medial
        };
        let zc = self.condyle_spacing / 2.0 * z.signum();
        self.compartment(side).height(x, z - zc) + self.insert_thickness
    }

    /// Closed femoral component: both condyles (femur frame, metres).
    pub fn femoral_component(&self) -> TriMesh {
        let mut m = self.condyle(Side::Medial);
        m.append(&self.condyle(Side::Lateral));
        m
    }

    /// One closed condyle shell.
    pub fn condyle(&self, side: Side) -> TriMesh {
        let n_phi =
            ((self.posterior_angle - self.anterior_angle) / self.profile_step_deg).round() as usize;
        let nc = self.coronal_segments;
        let psi_max = (self.condyle_width / 2.0 / self.coronal_radius).asin();
        let zc = side.sign() * self.condyle_spacing / 2.0;
        let rc = self.coronal_radius;
        // cross-section loop: the outer surface — a rounded edge (turning from the side to the
        // arc), the articular arc, the other rounded edge — then the same points a shell
        // thickness inwards, reversed; the sides run straight inwards from the edges' ends
        // (no rounding for a radius outside (0, R_c) or an end angle not beyond the arc's)
        let beta_end = self.edge_end_angle.to_radians();
        let rounded = self.edge_radius > 0.0
            && self.edge_radius < rc
            && beta_end > psi_max + 1e-9
            && self.edge_segments > 0;
        let (re, ke) = if rounded {
            (self.edge_radius, self.edge_segments)
        } else {
            (0.0, 0)
        };
        let n_outer = nc + 1 + 2 * ke;
        let ring = 2 * n_outer;
        let mut vertices = Vec::with_capacity((n_phi + 1) * ring);
        for i in 0..=n_phi {
            let phi = self.anterior_angle
                + (self.posterior_angle - self.anterior_angle) * i as f64 / n_phi as f64;
            let ((cx, cy), (nx, ny)) = self.profile(phi);
            let c = Vec3::new(cx, cy, zc);
            let n = Vec3::new(nx, ny, 0.0);
            let centre = c - rc * n;
            let dir = |a: f64| a.cos() * n + a.sin() * Vec3::z();
            let mut outer = Vec::with_capacity(n_outer);
            // an edge: normal angle from ±β_end (where the side wall starts) to ±ψ_max (the
            // arc's end), radius re, tangent to the arc there
            let edge = |sign: f64, k: usize| {
                let beta = sign * (beta_end + (psi_max - beta_end) * k as f64 / ke as f64);
                centre + (rc - re) * dir(sign * psi_max) + re * dir(beta)
            };
            outer.extend((0..ke).map(|k| edge(-1.0, k)));
            for j in 0..=nc {
                let psi = -psi_max + 2.0 * psi_max * j as f64 / nc as f64;
                outer.push(centre + rc * dir(psi));
            }
            outer.extend((0..ke).rev().map(|k| edge(1.0, k)));
            let inner: Vec<Vec3> = outer.iter().map(|p| p - self.thickness * n).collect();
            vertices.extend(outer.iter().map(|p| p * 1e-3));
            vertices.extend(inner.iter().rev().map(|p| p * 1e-3));
        }
        let idx = |i: usize, j: usize| (i * ring + j % ring) as u32;
        let mut faces = Vec::new();
        for i in 0..n_phi {
            for j in 0..ring {
                let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j + 1), idx(i + 1, j));
                faces.push([a, c, b]);
                faces.push([a, d, c]);
            }
        }
        // end caps: quads between outer[j] and inner[j] (loop positions j and ring-1-j)
        for (i, flip) in [(0usize, false), (n_phi, true)] {
            for j in 0..n_outer - 1 {
                let (a, b) = (idx(i, j), idx(i, j + 1));
                let (c, d) = (idx(i, ring - 2 - j), idx(i, ring - 1 - j));
                if flip {
                    faces.push([a, c, b]);
                    faces.push([a, d, c]);
                } else {
                    faces.push([a, b, c]);
                    faces.push([a, c, d]);
                }
            }
        }
        let mut m = TriMesh { vertices, faces };
        if m.signed_volume() < 0.0 {
            for f in &mut m.faces {
                f.swap(1, 2);
            }
        }
        m
    }

    /// The condyle's outer (articular) surface closed by a fan from its boundary loop to one
    /// apex on the flexion axis (the distal arc's centre), as some exporters close a surface:
    /// a watertight mesh with long, thin triangles (femur frame, metres, outward-wound); the
    /// loop runs along the rounded edges' ends where there are any.
    pub fn fan_closed_condyle(&self, side: Side) -> TriMesh {
        let shell = self.condyle(side);
        let n_outer = self.coronal_segments + 1 + 2 * self.edge_segments;
        let ring = 2 * n_outer;
        let rows = shell.vertices.len() / ring;
        let mut vertices = Vec::new();
        for i in 0..rows {
            vertices.extend_from_slice(&shell.vertices[i * ring..i * ring + n_outer]);
        }
        let at = |i: usize, j: usize| (i * n_outer + j) as u32;
        let mut faces = Vec::new();
        for i in 0..rows - 1 {
            for j in 0..n_outer - 1 {
                faces.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
                faces.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
            }
        }
        let n_grid = faces.len();
        // the boundary loop, around the grid
        let mut lp = Vec::new();
        lp.extend((0..n_outer - 1).map(|j| at(0, j)));
        lp.extend((0..rows - 1).map(|i| at(i, n_outer - 1)));
        lp.extend((1..n_outer).rev().map(|j| at(rows - 1, j)));
        lp.extend((1..rows).rev().map(|i| at(i, 0)));
        let (cx, cy) = self.distal_centre();
        let apex = vertices.len() as u32;
        vertices.push(Vec3::new(cx, cy, side.sign() * self.condyle_spacing / 2.0) * 1e-3);
        for k in 0..lp.len() {
            faces.push([apex, lp[(k + 1) % lp.len()], lp[k]]);
        }
        let mut m = TriMesh { vertices, faces };
        if m.check_oriented(std::path::Path::new("fan")).is_err() {
            // the fan wound against the grid: turn it
            for f in &mut m.faces[n_grid..] {
                f.swap(1, 2);
            }
        }
        if m.signed_volume() < 0.0 {
            for f in &mut m.faces {
                f.swap(1, 2);
            }
        }
        m
    }

    /// The insert half's articular surface alone: an open mesh (tibia frame, metres).
    pub fn insert_surface(&self, side: Side) -> TriMesh {
        let closed = self.insert_half(side);
        let nx = (self.insert_ap / self.insert_grid).round() as usize;
        let nz = (self.insert_ml / 2.0 / self.insert_grid).round() as usize;
        // the top grid's vertices come first, and only they are used
        let faces = closed.faces[..2 * nx * nz].to_vec();
        let used = (nx + 1) * (nz + 1);
        debug_assert!(faces.iter().flatten().all(|&v| (v as usize) < used));
        TriMesh {
            faces,
            vertices: closed.vertices[..used].to_vec(),
        }
    }

    /// A coarse implant for the mesh contacts' model (`assets/models/tka_meshes.toml`):
    /// ≈ 730 articular triangles a condyle (6° profile steps, 12 coronal segments), no rounded
    /// edges, the posterior arc to 120°.
    pub fn coarse() -> ImplantParams {
        ImplantParams {
            profile_step_deg: 6.0,
            coronal_segments: 12,
            edge_radius: 0.0,
            edge_segments: 0,
            posterior_angle: 120.0,
            ..ImplantParams::default()
        }
    }

    /// The implant of the mesh contacts' model (`assets/models/tka_meshes.toml`): 3° profile
    /// steps, 12 coronal segments and two segments a rounded edge — ≈ 2 000 articular
    /// triangles a condyle — the posterior arc to 150°. On [`ImplantParams::coarse`]'s
    /// condyles the quasi-static flexion stalls (docs/validation.md, "The mesh contacts'
    /// model").
    pub fn mesh_model() -> ImplantParams {
        ImplantParams {
            profile_step_deg: 3.0,
            coronal_segments: 12,
            edge_segments: 2,
            posterior_angle: 150.0,
            ..ImplantParams::default()
        }
    }

    /// The squat case study's implant (thesis §3.3): the medium component with the insert
    /// `design` (`mp`, `uc`; [`InsertDesign::named`]), scaled ×[`SQUAT_SCALE`] to the
    /// patient, its insert gridded so that each articular triangle — an elastic-foundation
    /// element — is 4 mm² (Table 9: a 2.83 mm grid once scaled).
    pub fn squat(design: &str) -> ImplantParams {
        ImplantParams {
            insert_design: InsertDesign::named(design),
            insert_grid: 8f64.sqrt() / SQUAT_SCALE,
            ..ImplantParams::default()
        }
        .scaled(SQUAT_SCALE)
    }

    /// Closed insert half (tibia frame, metres), from the midline to the rim.
    pub fn insert_half(&self, side: Side) -> TriMesh {
        let s = side.sign();
        let h = self.insert_grid;
        let nx = (self.insert_ap / h).round() as usize;
        let nz = (self.insert_ml / 2.0 / h).round() as usize;
        let x_of = |i: usize| -self.insert_ap / 2.0 + self.insert_ap * i as f64 / nx as f64;
        let z_of = |k: usize| s * self.insert_ml / 2.0 * k as f64 / nz as f64;
        let mut vertices = Vec::new();
        for i in 0..=nx {
            for k in 0..=nz {
                let (x, z) = (x_of(i), z_of(k));
                vertices.push(Vec3::new(x, self.insert_height(x, z), z) * 1e-3);
            }
        }
        let top = |i: usize, k: usize| (i * (nz + 1) + k) as u32;
        let mut faces = Vec::new();
        for i in 0..nx {
            for k in 0..nz {
                let (a, b, c, d) = (top(i, k), top(i + 1, k), top(i + 1, k + 1), top(i, k + 1));
                faces.push([a, c, b]);
                faces.push([a, d, c]);
            }
        }
        // boundary loop of the top grid, and its copy on the tray (y = 0)
        let mut boundary = Vec::new();
        for i in 0..nx {
            boundary.push((i, 0));
        }
        for k in 0..nz {
            boundary.push((nx, k));
        }
        for i in (1..=nx).rev() {
            boundary.push((i, nz));
        }
        for k in (1..=nz).rev() {
            boundary.push((0, k));
        }
        let base = vertices.len() as u32;
        for &(i, k) in &boundary {
            vertices.push(Vec3::new(x_of(i), 0.0, z_of(k)) * 1e-3);
        }
        let centre = vertices.len() as u32;
        vertices.push(Vec3::new(0.0, 0.0, s * self.insert_ml / 4.0) * 1e-3);
        let nb = boundary.len();
        let n_top = faces.len();
        for b in 0..nb {
            let (t0, t1) = (
                top(boundary[b].0, boundary[b].1),
                top(boundary[(b + 1) % nb].0, boundary[(b + 1) % nb].1),
            );
            let (b0, b1) = (base + b as u32, base + ((b + 1) % nb) as u32);
            faces.push([t0, b0, b1]);
            faces.push([t0, b1, t1]);
            faces.push([centre, b1, b0]);
        }
        let mut m = TriMesh { vertices, faces };
        if m.check_closed(std::path::Path::new("insert")).is_err() {
            for f in &mut m.faces[n_top..] {
                f.swap(1, 2);
            }
        }
        if m.signed_volume() < 0.0 {
            for f in &mut m.faces {
                f.swap(1, 2);
            }
        }
        m
    }

    /// Tibial tray: plate under the insert plus a keel (tibia frame, metres).
    pub fn tray(&self) -> TriMesh {
        let t = self.tray_thickness;
        let mut m = box_mesh(Vec3::new(self.insert_ap, t, self.insert_ml) * 1e-3)
            .transformed(&Mat3::identity(), &(Vec3::new(0.0, -t / 2.0, 0.0) * 1e-3));
        let keel = cylinder_mesh(7e-3, -40e-3, -t * 1e-3, 24);
        let to_y = Mat3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0); // z → y
        m.append(&keel.transformed(&to_y, &Vec3::zeros()));
        m
    }
}

/// Circular arc of radius r within |u| ≤ w, continued by its tangent lines beyond: the
/// sagitta of a dish, C¹ (any length unit), with its first and second derivatives.
pub(crate) fn arc_line(u: f64, r: f64, w: f64) -> (f64, f64, f64) {
    let a = u.abs();
    if a <= w {
        let q = (r * r - a * a).sqrt();
        (r - q, u / q, r * r / (q * q * q))
    } else {
        let q = (r * r - w * w).sqrt();
        (r - q + (a - w) * w / q, u.signum() * w / q, 0.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fan-closed condyle is watertight and wound outward, its fan triangles thin (the
    /// trait it stands for); the insert surface is open, one boundary loop, only used vertices.
    #[test]
    fn fan_closed_condyles_and_open_insert_surfaces() {
        let p = ImplantParams::coarse();
        for side in [Side::Medial, Side::Lateral] {
            let c = p.fan_closed_condyle(side);
            c.check_closed(std::path::Path::new("fan")).unwrap();
            let r = crate::geometry::mesh_report::MeshReport::of(
                &c,
                crate::geometry::mesh::MeshUnit::M,
                1.0,
            );
            assert_eq!(r.verdict, crate::geometry::mesh_report::Verdict::Closed);
            // 27 profile steps × 12 coronal segments, twice, and a fan over the 78 boundary edges
            assert_eq!(c.faces.len(), 2 * 27 * 12 + 78);
            // the fan's triangles reach from the rim to the axis: long and thin
            let fan_aspect = (648..c.faces.len())
                .map(|f| {
                    let [a, b, d] = c.tri(f);
                    let l = (b - a).norm().max((d - b).norm()).max((a - d).norm());
                    l * l / (b - a).cross(&(d - a)).norm()
                })
                .fold(0.0, f64::max);
            assert!(fan_aspect > 5.0, "{fan_aspect}");
            let s = p.insert_surface(side);
            let r = crate::geometry::mesh_report::MeshReport::of(
                &s,
                crate::geometry::mesh::MeshUnit::M,
                1.0,
            );
            assert_eq!(
                r.verdict,
                crate::geometry::mesh_report::Verdict::OpenSurface
            );
            assert_eq!(r.boundary_loops, 1);
            let mut used = vec![false; s.vertices.len()];
            for &v in s.faces.iter().flatten() {
                used[v as usize] = true;
            }
            assert!(used.iter().all(|&u| u));
        }
    }
    use std::path::Path;

    #[test]
    fn implant_parts_are_closed_and_sized() {
        let p = ImplantParams::default();
        for (name, m) in [
            ("medial condyle", p.condyle(Side::Medial)),
            ("lateral condyle", p.condyle(Side::Lateral)),
            ("medial insert", p.insert_half(Side::Medial)),
            ("lateral insert", p.insert_half(Side::Lateral)),
        ] {
            m.check_closed(Path::new(name)).unwrap();
        }
        // the rounded edges widen each condyle beyond its 24 mm articular arc: (R_c − r_e)
        // sin ψ_max + r_e sin β_end = 15 · 0.6 + 5 sin 58° = 13.24 mm each side of its centre;
        // sharp, 12 mm
        for (edge, ml) in [
            (5.0, 44.0 + 2.0 * (9.0 + 5.0 * 58f64.to_radians().sin())),
            (0.0, 44.0 + 24.0),
        ] {
            let f = ImplantParams {
                edge_radius: edge,
                ..p.clone()
            }
            .femoral_component();
            f.check_closed(Path::new("femoral component")).unwrap();
            let (lo, hi) = f.bounding_box().unwrap();
            let ml_mm = (hi.z - lo.z) * 1e3;
            assert!(
                (ml_mm - ml).abs() < 0.01,
                "edge radius {edge} mm: ML width {ml_mm} mm"
            );
        }
        // profile is tangent-continuous at the transition
        let (a, na) = p.profile(p.transition_angle - 1e-9);
        let (b, nb) = p.profile(p.transition_angle + 1e-9);
        assert!((a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6);
        assert!((na.0 - nb.0).abs() < 1e-9);
        // insert dwell point thickness
        assert!((p.insert_height(0.0, 22.0) - 10.0).abs() < 1e-12);
        let ins = p.insert_half(Side::Medial);
        let (lo, hi) = ins.bounding_box().unwrap();
        assert!(lo.z.abs() < 1e-12 && (hi.z - 0.035).abs() < 1e-12);
    }

    /// The condyle's outer section turns smoothly from the articular arc over its rounded
    /// edges (every segment by little more than the arc's own step, far below the distance
    /// structure's 30° crease angle, so normals and walks pass), by 2 β_end = 116° in all,
    /// and meets the side walls at a crease (their faces keep their own normals) of
    /// 90° − β_end plus half an edge segment: 34°, where the sharp edge had 53°.
    #[test]
    fn rounded_condyle_edges_are_smooth_and_fine() {
        let p = ImplantParams::default();
        let m = p.condyle(Side::Lateral);
        let n_outer = p.coronal_segments + 1 + 2 * p.edge_segments;
        let ring = 2 * n_outer;
        let outer = &m.vertices[ring * 40..ring * 40 + n_outer];
        let turns: Vec<f64> = outer
            .windows(3)
            .map(|w| {
                ((w[1] - w[0]).normalize().dot(&(w[2] - w[1]).normalize()))
                    .clamp(-1.0, 1.0)
                    .acos()
                    .to_degrees()
            })
            .collect();
        let psi_max = (p.condyle_width / 2.0 / p.coronal_radius)
            .asin()
            .to_degrees();
        let (arc_step, edge_step) = (
            2.0 * psi_max / p.coronal_segments as f64,
            (p.edge_end_angle - psi_max) / p.edge_segments as f64,
        );
        assert!(
            turns.iter().all(|&t| t < 1.5 * arc_step.max(edge_step)),
            "{turns:?} (arc {arc_step}°, edge {edge_step}°)"
        );
        let total: f64 = turns.iter().sum::<f64>() + edge_step;
        assert!((total - 2.0 * p.edge_end_angle).abs() < 1e-6, "{total}°");
        // the face normals of the first edge segment and of the side wall beside it
        let normal = |f: usize| {
            let [a, b, c] = m.tri(f);
            (b - a).cross(&(c - a)).normalize()
        };
        let (edge, wall) = (normal(2 * (40 * ring)), normal(2 * (40 * ring + ring - 1)));
        let crease = edge.dot(&wall).clamp(-1.0, 1.0).acos().to_degrees();
        let want = 90.0 - p.edge_end_angle + edge_step / 2.0;
        assert!(
            (crease - want).abs() < 0.1 && crease > 30.0,
            "wall to edge {crease}° (expected {want}°)"
        );
    }
}
