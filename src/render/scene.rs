//! What the 3D view draws, built from a model configuration and posed at a result row: the
//! bones and implant parts, the bundles as tubes coloured by tension, per compartment an arrow
//! for its contact force and its contact track, and the inserts painted by their gap to the
//! femoral component ([`super::gap`]). In the femur frame, millimetres (x anterior, y proximal,
//! z medial for the left knee); the tibial group posed from the row's Grood–Suntay
//! coordinates.

use super::gap::{gaps, painted, Component, Insert};
use super::lod::{
    coarse_mesh, part_tris, PartTris, BONE_COARSE_CELL_MM, COARSE_CELL_MM, VERTEX_FLOATS,
};
use genu_core::analysis::jcs::{tibia_from_grood_suntay, Jcs};
use genu_core::force::{Attachment, Category};
use genu_core::math::Vec3;
use genu_core::mech::Pose;
use genu_core::model::{Model, Variation};
use genu_core::record::Record;
use nalgebra::{Matrix4, Vector3};

/// One ligament bundle for display: its name and path (body, COM-relative point).
struct Bundle {
    name: String,
    path: Vec<Attachment>,
}

/// How far from the joint's parts' box (m) a bundle's attachment or via point is still framed
/// by the view presets: beyond a knee's collateral, cruciate and capsular attachments, short of
/// a band's origin on the pelvis or the greater trochanter (≈ 400 mm away).
pub const FRAME_REACH_M: f64 = 0.1;

/// Everything drawn, built from a model configuration.
pub struct Scene {
    /// The variation it was built for.
    pub variation: Variation,
    /// Fixed (femoral) parts: their triangles in their own frames (see [`PartTris`]) and
    /// where the assembly puts them (world from part, mm).
    pub(crate) femur_parts: Vec<(std::sync::Arc<PartTris>, Matrix4<f32>)>,
    /// Tibial parts but the inserts, as the femoral ones (the tibia's motion from the
    /// assembly on top: [`Scene::frame`]).
    pub(crate) tibia_parts: Vec<(std::sync::Arc<PartTris>, Matrix4<f32>)>,
    /// The inserts, as the tibial parts.
    pub(crate) insert_parts: Vec<(std::sync::Arc<PartTris>, Matrix4<f32>)>,
    tibia_body: genu_core::mech::BodyId,
    states: Vec<Pose>,
    pub(crate) femur_frame: Pose,
    tibia_offset: Pose,
    left: bool,
    bundles: Vec<Bundle>,
    /// Per compartment: name and its insert's top (tibia frame; for the arrows' bases and the
    /// contact tracks).
    inserts: Vec<(String, InsertTop)>,
    /// The joint's parts (components, tray, inserts) as their bounding boxes' corners at the
    /// assembly (world, m), femoral and tibial: what the view's presets frame.
    joint_femur: Vec<Vec3>,
    joint_tibia: Vec<Vec3>,
    /// The femoral components and the inserts as the gap on the inserts measures them.
    components: Vec<Component>,
    gap_inserts: Vec<Insert>,
}

/// The inserts painted by their gap to the femoral component at a row ([`Scene::gap_paint`]).
pub struct GapPaint {
    /// The inserts' painted triangles and placements, as [`Scene`]'s inserts.
    pub(crate) parts: Vec<(std::sync::Arc<PartTris>, Matrix4<f32>)>,
    /// Per compartment (an insert half, or a one-piece insert's medial and lateral halves): its
    /// name and its smallest gap (mm, the nearest of its vertices;
    /// negative: the contact's penetration; `INFINITY`: beyond
    /// [`GAP_MAX_MM`](super::gap::GAP_MAX_MM)).
    pub min_gap_mm: Vec<(String, f64)>,
    /// Every insert vertex (the full meshes'): where it is in the world (mm), its gap (mm, as
    /// `min_gap_mm`'s) and its compartment (an index into `min_gap_mm`).
    pub points: Vec<(Vec3, f64, usize)>,
}

/// Whether a part is one of the joint's (the implant's components, tray and inserts), which
/// the presets frame.
fn in_joint(name: &str) -> bool {
    ["component", "insert", "tray"]
        .iter()
        .any(|k| name.contains(k))
}

/// The corners of a mesh's bounding box placed at `world` (m).
fn box_corners(mesh: &genu_core::geometry::mesh::TriMesh, world: &Pose) -> Vec<Vec3> {
    let Some((lo, hi)) = mesh.bounding_box() else {
        return Vec::new();
    };
    (0..8)
        .map(|k| {
            let c = Vec3::new(
                if k & 1 == 0 { lo.x } else { hi.x },
                if k & 2 == 0 { lo.y } else { hi.y },
                if k & 4 == 0 { lo.z } else { hi.z },
            );
            world.apply(&c)
        })
        .collect()
}

/// A part's colour and material by its name: the polyethylene insert off-white with a
/// blue cast, matte; the cobalt-chrome and titanium components metal; bones matte ivory.
fn colour_of(name: &str) -> [f32; 4] {
    if is_insert(name) {
        [INSERT_RGB[0], INSERT_RGB[1], INSERT_RGB[2], 0.0]
    } else if name.contains("component") || name.contains("tray") {
        [0.70, 0.72, 0.76, 1.0]
    } else {
        [0.86, 0.80, 0.66, 0.0]
    }
}

/// The insert's colour (display-encoded): polyethylene, off-white with a blue cast.
pub const INSERT_RGB: [f32; 3] = [0.86, 0.88, 0.93];

/// Whether a part is a femoral component (what the gap on the insert is measured to).
fn is_component(name: &str) -> bool {
    name.contains("component")
}

/// The compartments an insert serves and, per compartment, which of its mesh's vertices are
/// its: each contact that samples it (`sides`: the model's), all of them or, for a
/// `sampled_side`, the corners of the triangles whose centroids lie on the plane's side (the
/// triangles the contact samples); sampled by no contact, the side its name says
/// ("insert_medial"), or else its name.
fn compartments_of(
    name: &str,
    mesh: &genu_core::geometry::mesh::TriMesh,
    sides: &[genu_core::model::ContactSide],
) -> Vec<(String, Vec<bool>)> {
    let mine: Vec<(String, Vec<bool>)> = sides
        .iter()
        .filter(|c| c.sampled == name)
        .map(|c| {
            let Some((p, n)) = c.side else {
                return (c.contact.clone(), vec![true; mesh.vertices.len()]);
            };
            let mut on = vec![false; mesh.vertices.len()];
            for (t, f) in mesh.faces.iter().enumerate() {
                let centroid = mesh.tri(t).iter().sum::<Vec3>() / 3.0;
                if (centroid - p).dot(&n) > 0.0 {
                    for &v in f {
                        on[v as usize] = true;
                    }
                }
            }
            (c.contact.clone(), on)
        })
        .collect();
    if !mine.is_empty() {
        return mine;
    }
    let label = ["medial", "lateral"]
        .into_iter()
        .find(|s| name.contains(s))
        .unwrap_or(name);
    vec![(label.to_string(), vec![true; mesh.vertices.len()])]
}

/// Whether a part is an insert (drawn see-through on request).
fn is_insert(name: &str) -> bool {
    name.contains("insert")
}

impl std::fmt::Debug for Scene {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scene")
            .field("variation", &self.variation)
            .field(
                "femur_triangles",
                &self
                    .femur_parts
                    .iter()
                    .map(|p| p.0[0].len() / (3 * VERTEX_FLOATS))
                    .sum::<usize>(),
            )
            .field(
                "tibia_triangles",
                &self
                    .tibia_parts
                    .iter()
                    .chain(&self.insert_parts)
                    .map(|p| p.0[0].len() / (3 * VERTEX_FLOATS))
                    .sum::<usize>(),
            )
            .field("bundles", &self.bundles.len())
            .finish_non_exhaustive()
    }
}

impl Scene {
    /// Builds the scene of a model configuration.
    pub fn new(model: &Model) -> Scene {
        let tibia_body = model.tibia_frame.0;
        let states: Vec<Pose> = model.assembly.iter().map(|s| s.world_from_body).collect();
        let (mut femur_parts, mut tibia_parts, mut insert_parts) =
            (Vec::new(), Vec::new(), Vec::new());
        let mut inserts = Vec::new();
        let (mut components, mut gap_inserts) = (Vec::new(), Vec::new());
        let (mut joint_femur, mut joint_tibia) = (Vec::new(), Vec::new());
        let (mut all_femur, mut all_tibia) = (Vec::new(), Vec::new());
        for part in model.parts.iter().filter(|p| p.shown) {
            let Some(mesh) = &part.mesh else { continue };
            let world = states[part.body].compose(&part.body_from_part);
            let corners = box_corners(mesh, &world);
            let (joint, all) = if part.body == tibia_body {
                (&mut joint_tibia, &mut all_tibia)
            } else {
                (&mut joint_femur, &mut all_femur)
            };
            if in_joint(&part.name) {
                joint.extend(corners.iter().copied());
            }
            all.extend(corners);
            let out = if part.body != tibia_body {
                &mut femur_parts
            } else if is_insert(&part.name) {
                &mut insert_parts
            } else {
                &mut tibia_parts
            };
            let cell = if in_joint(&part.name) {
                COARSE_CELL_MM
            } else {
                BONE_COARSE_CELL_MM
            };
            let tris = part_tris(mesh, colour_of(&part.name), cell);
            out.push((tris.clone(), mm_matrix(&world)));
            if part.body != tibia_body && is_component(&part.name) && !mesh.faces.is_empty() {
                components.push(Component {
                    sdf: genu_core::model::placed_sdf(mesh, &part.body_from_part),
                    world_from_sdf: states[part.body],
                });
            }
            if is_insert(&part.name) {
                let to_tibia = model.tibia_frame.1.inverse().compose(&part.body_from_part);
                let verts: Vec<Vec3> = mesh.vertices.iter().map(|v| to_tibia.apply(v)).collect();
                let halves = compartments_of(&part.name, mesh, &model.contact_sides);
                for (name, on) in &halves {
                    let mine = verts.iter().zip(on).filter(|(_, &o)| o).map(|(v, _)| *v);
                    inserts.push((name.clone(), InsertTop::new(mine.collect())));
                }
                gap_inserts.push(Insert {
                    halves,
                    mesh: mesh.clone(),
                    world_from_part: world,
                    tris,
                    coarse: coarse_mesh(mesh, cell),
                });
            }
        }
        let bundles = model
            .system
            .forces
            .iter()
            .filter(|f| f.category() == Category::Ligament)
            .map(|f| Bundle {
                name: f.name().to_string(),
                path: f.path().to_vec(),
            })
            .collect();
        let femur_frame = states[model.femur_frame.0].compose(&model.femur_frame.1);
        if joint_femur.is_empty() && joint_tibia.is_empty() {
            // no part named as an implant's: the whole model
            (joint_femur, joint_tibia) = (all_femur, all_tibia);
        }
        Scene {
            variation: model.variation,
            femur_parts,
            tibia_parts,
            insert_parts,
            tibia_body,
            states,
            femur_frame,
            tibia_offset: model.tibia_frame.1,
            left: model.side == "left",
            bundles,
            inserts,
            joint_femur,
            joint_tibia,
            components,
            gap_inserts,
        }
    }

    /// The inserts painted by their gap to the femoral components at a result row (see
    /// [`super::gap`]); none without a femoral component or an insert.
    pub fn gap_paint(&self, rec: Option<&Record>, row: usize) -> Option<GapPaint> {
        if self.components.is_empty() || self.gap_inserts.is_empty() {
            return None;
        }
        let moved = self
            .tibia_pose(rec, row)
            .compose(&self.states[self.tibia_body].inverse());
        let mut parts = Vec::new();
        let mut min_gap_mm = Vec::new();
        let mut points = Vec::new();
        for insert in &self.gap_inserts {
            let g = gaps(insert, &moved, &self.components);
            let first = min_gap_mm.len();
            for (name, on) in &insert.halves {
                let least = g[0]
                    .iter()
                    .zip(on)
                    .filter(|(_, &o)| o)
                    .fold(f64::INFINITY, |m, (d, _)| m.min(*d));
                min_gap_mm.push((name.clone(), least));
            }
            let place = moved.compose(&insert.world_from_part);
            for (i, (v, d)) in insert.mesh.vertices.iter().zip(&g[0]).enumerate() {
                let half = insert.halves.iter().position(|h| h.1[i]).unwrap_or(0);
                points.push((place.apply(v) * 1e3, *d, first + half));
            }
            let placed = mm_matrix(&insert.world_from_part);
            parts.push((std::sync::Arc::new(painted(insert, &g)), placed));
        }
        Some(GapPaint {
            parts,
            min_gap_mm,
            points,
        })
    }

    /// Where the axial preset looks from at a result row, and what it shows up (the femur
    /// frame): along the tibia's long axis from proximal, tilted 4° posteriorly, the tibia's
    /// anterior up.
    pub fn axial_eye(&self, rec: Option<&Record>, row: usize) -> ([f32; 3], [f32; 3]) {
        let tibia = self.tibia_pose(rec, row).compose(&self.tibia_offset);
        let r = self.femur_frame.r.transpose() * tibia.r;
        let e = r * Vec3::y() - r * Vec3::x() * 4f64.to_radians().tan();
        let a = r * Vec3::x();
        (
            [e.x as f32, e.y as f32, e.z as f32],
            [a.x as f32, a.y as f32, a.z as f32],
        )
    }

    /// The points a preset frames at a result row (the assembly without one), in the femur
    /// frame (mm): the joint's parts' box corners — the tibial ones where the row puts the
    /// tibia; without `femoral`, the tibial ones alone (the axial view) — and the bundles'
    /// attachments and via points within [`FRAME_REACH_M`] of the parts' box (a band from the
    /// pelvis, the iliotibial, would otherwise frame the whole thigh).
    pub fn joint_points(&self, rec: Option<&Record>, row: usize, femoral: bool) -> Vec<[f32; 3]> {
        let now = self.tibia_pose(rec, row);
        let moved = now.compose(&self.states[self.tibia_body].inverse());
        let mut world: Vec<Vec3> = self.joint_tibia.iter().map(|p| moved.apply(p)).collect();
        if femoral {
            world.extend(self.joint_femur.iter().copied());
        }
        let (lo, hi) = world.iter().fold(
            (Vec3::repeat(f64::INFINITY), Vec3::repeat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.inf(p), hi.sup(p)),
        );
        // distance to the parts' box (none: every attachment is near)
        let any = !world.is_empty();
        let near = move |p: &Vec3| !any || (p - p.sup(&lo).inf(&hi)).norm() <= FRAME_REACH_M;
        for b in &self.bundles {
            for a in &b.path {
                // the axial view frames the tibial attachments only
                if femoral || a.body == self.tibia_body {
                    let p = self.attachment_at(a, &now);
                    if near(&p) {
                        world.push(p);
                    }
                }
            }
        }
        world
            .iter()
            .map(|p| {
                let q = self.femur_frame.inverse_apply(p) * 1e3;
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect()
    }

    /// Where a bundle's attachment is in the world (m) with the tibia at `tibia` (its body's
    /// pose; the other bodies where the assembly puts them).
    fn attachment_at(&self, a: &Attachment, tibia: &Pose) -> Vec3 {
        if a.body == self.tibia_body {
            tibia.apply(&a.local)
        } else {
            self.states[a.body].apply(&a.local)
        }
    }

    /// Whether the knee is a left one.
    pub fn left(&self) -> bool {
        self.left
    }

    /// The tibial body's pose at a result row (or the assembly without one).
    fn tibia_pose(&self, rec: Option<&Record>, row: usize) -> Pose {
        let Some(rec) = rec else {
            return self.states[self.tibia_body];
        };
        let get = |c: &str| {
            rec.index(c)
                .and_then(|i| rec.rows.get(row).and_then(|r| r[i]))
        };
        let (Some(fl), Some(va), Some(ir), Some(an), Some(me), Some(pr)) = (
            get("flexion_deg"),
            get("tibia_varus_deg"),
            get("internal_rotation_deg"),
            get("anterior_mm"),
            get("medial_mm"),
            get("proximal_mm"),
        ) else {
            return self.states[self.tibia_body];
        };
        let j = Jcs {
            flexion_deg: fl,
            varus_deg: va,
            internal_rotation_deg: ir,
            anterior_mm: an,
            medial_mm: me,
            proximal_mm: pr,
        };
        tibia_from_grood_suntay(&self.femur_frame, &j, self.left)
            .compose(&self.tibia_offset.inverse())
    }

    /// Each bundle at a row: its name, its force (N; 0 without a result) and its path's
    /// points in the world (mm).
    pub fn bundle_paths(&self, rec: Option<&Record>, row: usize) -> Vec<(String, f64, Vec<Vec3>)> {
        let now = self.tibia_pose(rec, row);
        let value =
            |c: &str| rec.and_then(|r| r.index(c).and_then(|i| r.rows.get(row).and_then(|x| x[i])));
        self.bundles
            .iter()
            .map(|b| {
                let pts = b
                    .path
                    .iter()
                    .map(|a| self.attachment_at(a, &now) * 1e3)
                    .collect();
                let force = value(&format!("{}_force_N", b.name)).unwrap_or(0.0);
                (b.name.clone(), force, pts)
            })
            .collect()
    }

    /// Each compartment's contact track on its insert (the record's contact points over the
    /// run where it carries at least [`TRACK_MIN_N`], in the world at the row's tibial pose,
    /// mm, [`TRACK_LIFT_MM`] above the insert's surface) and the point at the row itself
    /// (none where the compartment carries less): (compartment, track, point).
    pub fn contact_tracks(
        &self,
        rec: Option<&Record>,
        row: usize,
    ) -> Vec<(String, Vec<Vec3>, Option<Vec3>)> {
        let Some(rec) = rec else {
            return Vec::new();
        };
        let frame_now = self.tibia_pose(Some(rec), row).compose(&self.tibia_offset);
        let side = if self.left { 1.0 } else { -1.0 };
        let mut out = Vec::new();
        for (name, verts) in &self.inserts {
            let (Some(f), Some(ap), Some(ml)) = (
                rec.values(&format!("{name}_contact_N")),
                rec.values(&format!("{name}_ap_mm")),
                rec.values(&format!("{name}_ml_mm")),
            ) else {
                continue;
            };
            let on_insert = |k: usize| {
                if !(f[k] >= TRACK_MIN_N && ap[k].is_finite() && ml[k].is_finite()) {
                    return None;
                }
                let (x, z) = (ap[k] * 1e-3, side * ml[k] * 1e-3);
                let y = verts.top(x, z)?;
                Some(frame_now.apply(&Vec3::new(x, y + TRACK_LIFT_MM * 1e-3, z)) * 1e3)
            };
            let track = (0..f.len()).filter_map(on_insert).collect();
            let at = (row < f.len()).then(|| on_insert(row)).flatten();
            out.push((name.clone(), track, at));
        }
        out
    }

    /// The tibial group's motion from the assembly (mm units) and, at a row, the bundles as
    /// tubes coloured by tension (`highlight`'s thicker), the contact tracks with the row's
    /// points as balls (`ring_points`: as rings on the insert around them, which leave the
    /// gap paint's contact patch in view) and the contact arrows as ribbons: triangles
    /// (position, colour), shaded here (the lines' shader draws colours as given).
    pub fn frame(
        &self,
        rec: Option<&Record>,
        row: usize,
        view_dir: &Vector3<f32>,
        highlight: Option<&str>,
        ring_points: bool,
    ) -> (Matrix4<f32>, Vec<f32>) {
        let now = self.tibia_pose(rec, row);
        let model = mm_matrix(&now.compose(&self.states[self.tibia_body].inverse()));
        let frame_now = now.compose(&self.tibia_offset);
        let value =
            |c: &str| rec.and_then(|r| r.index(c).and_then(|i| r.rows.get(row).and_then(|x| x[i])));
        let mut tris = Vec::new();
        let vd = Vec3::new(view_dir.x as f64, view_dir.y as f64, view_dir.z as f64);
        for (name, force, pts) in self.bundle_paths(rec, row) {
            let colour = tension_colour(force);
            let radius = if highlight == Some(name.as_str()) {
                HIGHLIGHT_TUBE_MM
            } else {
                TUBE_MM
            };
            for w in pts.windows(2) {
                tube(&mut tris, &w[0], &w[1], &vd, radius, colour);
            }
        }
        for (name, track, at) in self.contact_tracks(rec, row) {
            let colour = compartment_colour(&name);
            for w in track.windows(2) {
                tube(&mut tris, &w[0], &w[1], &vd, TRACK_MM, colour);
            }
            if let Some(p) = at {
                if ring_points {
                    let up = frame_now.r * Vec3::y();
                    ring(&mut tris, &p, &up, &vd, RING_MM, colour);
                } else {
                    ball(&mut tris, &p, &vd, 2.0, colour);
                }
            }
        }
        let side = if self.left { 1.0 } else { -1.0 };
        for (name, verts) in &self.inserts {
            let (Some(f), Some(ap), Some(ml)) = (
                value(&format!("{name}_contact_N")),
                value(&format!("{name}_ap_mm")),
                value(&format!("{name}_ml_mm")),
            ) else {
                continue;
            };
            let (x, z) = (ap * 1e-3, side * ml * 1e-3);
            let Some(y) = verts.top(x, z) else {
                continue;
            };
            let base = frame_now.apply(&Vec3::new(x, y, z)) * 1e3;
            let up = frame_now.r * Vec3::y();
            let len = arrow_scale(rec) * f;
            let tip = base + up * len;
            let colour = compartment_colour(name);
            ribbon(&mut tris, &base, &tip, &vd, 2.0, colour);
            // the head: two short strokes back from the tip
            let across = up.cross(&vd).try_normalize(1e-9).unwrap_or_else(Vec3::x);
            let head = (len * 0.25).clamp(3.0, 10.0);
            for s in [-1.0, 1.0] {
                ribbon(
                    &mut tris,
                    &tip,
                    &(tip - up * head + across * s * head * 0.6),
                    &vd,
                    2.0,
                    colour,
                );
            }
        }
        (model, tris)
    }
}

/// The longest a contact arrow is drawn (mm): about the femoral component's height, so the
/// largest arrow of a run stays in the view the presets frame.
pub const ARROW_MAX_MM: f64 = 40.0;

/// The arrows' scale for a run (mm per N): 0.6 mm/N, or less where the run's largest
/// compartment force would draw an arrow longer than [`ARROW_MAX_MM`] — one scale over the
/// whole run, so the arrows compare across the flexion.
pub fn arrow_scale(rec: Option<&Record>) -> f64 {
    let largest = rec.map_or(0.0, |r| {
        r.columns
            .iter()
            .filter(|c| c.ends_with("_contact_N") && *c != "total_contact_N")
            .flat_map(|c| r.values(c).unwrap_or_default())
            .fold(0.0, f64::max)
    });
    if largest * 0.6 > ARROW_MAX_MM {
        ARROW_MAX_MM / largest
    } else {
        0.6
    }
}

/// Slack grey → taut red, saturating at the calibration limit of 50 N.
pub fn tension_colour(force_n: f64) -> [f32; 3] {
    let t = (force_n / 50.0).clamp(0.0, 1.0) as f32;
    let (g, r) = ([0.62f32, 0.62, 0.62], [0.85f32, 0.05, 0.05]);
    [
        g[0] + (r[0] - g[0]) * t,
        g[1] + (r[1] - g[1]) * t,
        g[2] + (r[2] - g[2]) * t,
    ]
}

/// A pose (m) as the matrix that applies it to millimetres.
fn mm_matrix(p: &Pose) -> Matrix4<f32> {
    let (m, t) = (p.r, p.p * 1e3);
    Matrix4::new(
        m[(0, 0)] as f32,
        m[(0, 1)] as f32,
        m[(0, 2)] as f32,
        t.x as f32,
        m[(1, 0)] as f32,
        m[(1, 1)] as f32,
        m[(1, 2)] as f32,
        t.y as f32,
        m[(2, 0)] as f32,
        m[(2, 1)] as f32,
        m[(2, 2)] as f32,
        t.z as f32,
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// A contact track is drawn where its compartment carries at least this (N).
pub const TRACK_MIN_N: f64 = 1.0;
/// A contact track's height over the insert's surface (mm), so that it is not hidden in it.
pub const TRACK_LIFT_MM: f64 = 0.4;
/// A contact track's tube radius (mm).
const TRACK_MM: f64 = 0.5;

/// The medial compartment's colour (the plots' blue), the lateral's (red).
fn compartment_colour(name: &str) -> [f32; 3] {
    if name == "medial" {
        [0.12, 0.47, 0.71]
    } else {
        [0.84, 0.15, 0.16]
    }
}

/// How far from a point (in the tibia's transverse plane, m) an insert vertex counts for the
/// insert's top there.
const TOP_RADIUS: f64 = 1.5e-3;

/// The insert's top at (x, z) in the tibia frame (m): its highest vertex within
/// [`TOP_RADIUS`] of there; none off the insert — the brute force [`InsertTop::top`] answers as.
#[cfg(test)]
fn insert_top(verts: &[Vec3], x: f64, z: f64) -> Option<f64> {
    let y = verts
        .iter()
        .filter(|v| (v.x - x).powi(2) + (v.z - z).powi(2) < TOP_RADIUS.powi(2))
        .map(|v| v.y)
        .fold(f64::NEG_INFINITY, f64::max);
    y.is_finite().then_some(y)
}

/// An insert's vertices (tibia frame, m) binned on a grid of [`TOP_RADIUS`] cells in the
/// transverse plane: its top at a point (the highest vertex within the radius) without
/// scanning every vertex — the contact tracks ask for it at every row of a run, each frame.
struct InsertTop {
    verts: Vec<Vec3>,
    /// The grid's corner (x, z) and size (cells along x, along z).
    origin: (f64, f64),
    size: (usize, usize),
    /// Per cell (index ix · size.1 + iz): its vertices.
    cells: Vec<Vec<u32>>,
}

impl InsertTop {
    fn new(verts: Vec<Vec3>) -> InsertTop {
        if verts.is_empty() {
            return InsertTop {
                verts,
                origin: (0.0, 0.0),
                size: (0, 0),
                cells: Vec::new(),
            };
        }
        let (mut lo, mut hi) = (
            (f64::INFINITY, f64::INFINITY),
            (f64::NEG_INFINITY, f64::NEG_INFINITY),
        );
        for v in &verts {
            lo = (lo.0.min(v.x), lo.1.min(v.z));
            hi = (hi.0.max(v.x), hi.1.max(v.z));
        }
        let n = |a: f64, b: f64| ((b - a) / TOP_RADIUS).floor() as usize + 1;
        let size = (n(lo.0, hi.0), n(lo.1, hi.1));
        let mut cells = vec![Vec::new(); size.0 * size.1];
        for (i, v) in verts.iter().enumerate() {
            let (ix, iz) = (
                (((v.x - lo.0) / TOP_RADIUS).floor() as usize).min(size.0 - 1),
                (((v.z - lo.1) / TOP_RADIUS).floor() as usize).min(size.1 - 1),
            );
            cells[ix * size.1 + iz].push(i as u32);
        }
        InsertTop {
            verts,
            origin: lo,
            size,
            cells,
        }
    }

    /// The highest vertex within [`TOP_RADIUS`] of (x, z): the cell of the point and its eight
    /// neighbours hold every vertex that near.
    fn top(&self, x: f64, z: f64) -> Option<f64> {
        let (fx, fz) = (
            (x - self.origin.0) / TOP_RADIUS,
            (z - self.origin.1) / TOP_RADIUS,
        );
        if !(fx.is_finite() && fz.is_finite()) || fx < -1.0 || fz < -1.0 {
            return None;
        }
        let (cx, cz) = (fx.floor() as i64, fz.floor() as i64);
        let mut y = f64::NEG_INFINITY;
        for ix in (cx - 1).max(0)..=(cx + 1).min(self.size.0 as i64 - 1) {
            for iz in (cz - 1).max(0)..=(cz + 1).min(self.size.1 as i64 - 1) {
                for &i in &self.cells[ix as usize * self.size.1 + iz as usize] {
                    let v = &self.verts[i as usize];
                    if (v.x - x).powi(2) + (v.z - z).powi(2) < TOP_RADIUS.powi(2) {
                        y = y.max(v.y);
                    }
                }
            }
        }
        y.is_finite().then_some(y)
    }
}

/// A facet's display-encoded colour: its linear colour lit by its normal `n` against `view`
/// (towards the viewer, where the view's light is): Lambert, two-sided, with an ambient floor
/// of 0.35.
fn shade(linear: [f32; 3], n: &Vec3, view: &Vec3) -> [f32; 3] {
    let lit = (0.35 + 0.65 * n.dot(view).abs()) as f32;
    linear.map(|x| (x * lit).powf(1.0 / 2.2))
}

/// A ball of `radius` (mm) at `c`: an octahedron subdivided once, its facets lit by
/// [`shade`].
fn ball(out: &mut Vec<f32>, c: &Vec3, view: &Vec3, radius: f64, colour: [f32; 3]) {
    let axes = [Vec3::x(), Vec3::y(), Vec3::z()];
    let linear = colour.map(|x| x.powf(2.2));
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let (a, b, d) = (axes[0] * sx, axes[1] * sy, axes[2] * sz);
                let (ab, bd, da) = (
                    (a + b).normalize(),
                    (b + d).normalize(),
                    (d + a).normalize(),
                );
                for tri in [[a, ab, da], [ab, b, bd], [da, bd, d], [ab, bd, da]] {
                    let col = shade(linear, &(tri[0] + tri[1] + tri[2]).normalize(), view);
                    for v in tri {
                        let p = c + v * radius;
                        out.extend_from_slice(&[
                            p.x as f32, p.y as f32, p.z as f32, col[0], col[1], col[2],
                        ]);
                    }
                }
            }
        }
    }
}

/// A bundle's tube radius (mm), and a highlighted one's.
pub const TUBE_MM: f64 = 0.9;
/// See [`TUBE_MM`].
pub const HIGHLIGHT_TUBE_MM: f64 = 2.0;

/// Facets around a tube.
const TUBE_SIDES: usize = 8;

/// A tube of `radius` (mm) from `a` to `b`: [`TUBE_SIDES`] flat facets, each lit by
/// [`shade`].
fn tube(out: &mut Vec<f32>, a: &Vec3, b: &Vec3, view: &Vec3, radius: f64, c: [f32; 3]) {
    let d = b - a;
    let Some(axis) = d.try_normalize(1e-12) else {
        return;
    };
    let u = axis.cross(view).try_normalize(1e-9).unwrap_or_else(|| {
        axis.cross(&Vec3::x())
            .try_normalize(1e-9)
            .unwrap_or_else(Vec3::y)
    });
    let w = axis.cross(&u);
    let at = |k: usize| {
        let t = std::f64::consts::TAU * k as f64 / TUBE_SIDES as f64;
        u * t.cos() + w * t.sin()
    };
    let linear = c.map(|x| x.powf(2.2));
    for k in 0..TUBE_SIDES {
        let (n0, n1) = (at(k), at(k + 1));
        let col = shade(linear, &(n0 + n1).normalize(), view);
        let q = [
            a + n0 * radius,
            b + n0 * radius,
            b + n1 * radius,
            a + n1 * radius,
        ];
        for i in [0, 1, 2, 0, 2, 3] {
            let p = q[i];
            out.extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32, col[0], col[1], col[2]]);
        }
    }
}

/// The radius of the ring around a contact point on the painted insert (mm): clear of the
/// Hertz patch of a few hundred newtons (≈ 1–2 mm).
pub const RING_MM: f64 = 3.5;

/// A ring of `radius` (mm) around `c` in the plane normal to `normal`: [`TUBE_SIDES`] × 2
/// track-thick tube segments.
fn ring(out: &mut Vec<f32>, c: &Vec3, normal: &Vec3, view: &Vec3, radius: f64, colour: [f32; 3]) {
    let n = normal.try_normalize(1e-12).unwrap_or_else(Vec3::y);
    let u = n
        .cross(&Vec3::x())
        .try_normalize(1e-6)
        .unwrap_or_else(|| n.cross(&Vec3::z()).normalize());
    let w = n.cross(&u);
    let at = |k: usize| {
        let t = std::f64::consts::TAU * k as f64 / (2 * TUBE_SIDES) as f64;
        c + (u * t.cos() + w * t.sin()) * radius
    };
    for k in 0..2 * TUBE_SIDES {
        tube(out, &at(k), &at(k + 1), view, TRACK_MM, colour);
    }
}

/// A flat ribbon of `width` (mm) from `a` to `b`, facing the viewer.
fn ribbon(out: &mut Vec<f32>, a: &Vec3, b: &Vec3, view: &Vec3, width: f64, c: [f32; 3]) {
    let d = b - a;
    let Some(side) = d.cross(view).try_normalize(1e-12) else {
        return;
    };
    let o = side * (width / 2.0);
    let q = [a - o, a + o, b + o, b - o];
    for k in [0, 1, 2, 0, 2, 3] {
        let p = q[k];
        out.extend_from_slice(&[p.x as f32, p.y as f32, p.z as f32, c[0], c[1], c[2]]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(medial: &[f64], lateral: &[f64]) -> Record {
        let mut r = Record::new(
            [
                "driver_deg",
                "medial_contact_N",
                "lateral_contact_N",
                "total_contact_N",
            ]
            .map(String::from)
            .to_vec(),
        );
        for (k, (m, l)) in medial.iter().zip(lateral).enumerate() {
            r.rows
                .push(vec![Some(5.0 + k as f64), Some(*m), Some(*l), Some(m + l)]);
        }
        r
    }

    /// The shipped knee's scene and its quasi-static passive flexion.
    fn shipped_run() -> (Scene, Record) {
        let model = crate::source::Source::builtin()
            .model(&Default::default())
            .unwrap();
        let opts = genu_core::scenario::passive_flexion::FlexionOptions::from_model(
            &model,
            genu_core::scenario::passive_flexion::Solver::QuasiStatic,
        );
        let rec = genu_core::scenario::passive_flexion::run(&model, &opts).unwrap();
        (Scene::new(&model), rec)
    }

    /// A bundle's point beyond [`FRAME_REACH_M`] of the joint's parts (a band from the
    /// pelvis) is left out of the framing; its point near the joint is framed.
    #[test]
    fn a_band_from_afar_is_not_framed() {
        let (mut scene, rec) = shipped_run();
        let before = scene.joint_points(Some(&rec), 0, true).len();
        let femur = scene.bundles[0].path[0].body;
        let tibia = scene.tibia_body;
        let far = Vec3::new(0.0, 0.45, 0.02);
        let near = scene.bundles[0].path.last().unwrap().local + Vec3::new(0.0, -0.01, 0.0);
        scene.bundles.push(Bundle {
            name: "ITB".into(),
            path: vec![
                Attachment {
                    body: femur,
                    local: far,
                },
                Attachment {
                    body: tibia,
                    local: near,
                },
            ],
        });
        let points = scene.joint_points(Some(&rec), 0, true);
        assert_eq!(points.len(), before + 1);
        let far_mm = scene
            .femur_frame
            .inverse_apply(&scene.states[femur].apply(&far))
            * 1e3;
        assert!(points
            .iter()
            .all(|p| (Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64) - far_mm).norm() > 100.0));
    }

    /// Each preset, fitted at 10° and at 90° of the shipped knee's flexion, frames every
    /// part of the joint — the components', tray's and inserts' boxes, every bundle's
    /// attachments (the tibial ones alone in the axial view) — inside the view with the fit's
    /// margin, and tightly: the farthest point reaches beyond 80 % of the half-width or
    /// half-height; for a wide and a tall view.
    #[test]
    fn each_preset_frames_the_joint_at_the_cursor() {
        use crate::render::camera::{Camera, ViewPreset, FIT_MARGIN};
        let (scene, rec) = shipped_run();
        let flexion = rec.values("flexion_deg").unwrap();
        for at in [10.0, 90.0] {
            let row = (0..flexion.len())
                .min_by(|&a, &b| (flexion[a] - at).abs().total_cmp(&(flexion[b] - at).abs()))
                .unwrap();
            for v in ViewPreset::ALL {
                for aspect in [1.6f32, 0.7] {
                    let femoral = v != ViewPreset::Axial;
                    let points = scene.joint_points(Some(&rec), row, femoral);
                    // four parts' boxes and 12 attachments; the tibial three and six
                    let expected = if femoral { 8 * 4 + 12 } else { 8 * 3 + 6 };
                    assert_eq!(points.len(), expected, "{}", v.name());
                    let mut cam = Camera::preset(v, true);
                    if v == ViewPreset::Axial {
                        let (eye, up) = scene.axial_eye(Some(&rec), row);
                        cam.look_from(eye, up);
                    }
                    cam.fit(&points, aspect);
                    let (vp, _) = cam.view_proj(&scene.femur_frame, aspect);
                    let mut reach: f32 = 0.0;
                    for p in &points {
                        let q = scene
                            .femur_frame
                            .apply(&(Vec3::new(p[0] as f64, p[1] as f64, p[2] as f64) * 1e-3))
                            * 1e3;
                        let c =
                            vp * nalgebra::Vector4::new(q.x as f32, q.y as f32, q.z as f32, 1.0);
                        let (x, y) = (c.x / c.w, c.y / c.w);
                        assert!(c.w > 0.0, "{} at {at}°: a point behind the eye", v.name());
                        assert!(
                            x.abs() <= 1.0 - FIT_MARGIN + 1e-3
                                && y.abs() <= 1.0 - FIT_MARGIN + 1e-3,
                            "{} at {at}°, aspect {aspect}: {p:?} projects to ({x}, {y})",
                            v.name()
                        );
                        reach = reach.max(x.abs()).max(y.abs());
                    }
                    assert!(
                        reach > 0.8,
                        "{} at {at}°, aspect {aspect}: loose fit, {reach}",
                        v.name()
                    );
                }
            }
        }
    }

    /// The contact tracks follow the record: each point is the row's contact point (AP, ML in
    /// the tibia frame) on the insert's top, lifted 0.4 mm, wherever the compartment carries
    /// at least 1 N; the cursor's point is the row's own; the tracks move with the tibia.
    #[test]
    fn the_contact_tracks_lie_on_the_insert_where_the_record_puts_them() {
        let (scene, rec) = shipped_run();
        for row in [0, rec.rows.len() / 2, rec.rows.len() - 1] {
            let tracks = scene.contact_tracks(Some(&rec), row);
            assert_eq!(tracks.len(), 2);
            let frame_now = scene
                .tibia_pose(Some(&rec), row)
                .compose(&scene.tibia_offset);
            let side = if scene.left { 1.0 } else { -1.0 };
            for (name, track, at) in &tracks {
                let f = rec.values(&format!("{name}_contact_N")).unwrap();
                let ap = rec.values(&format!("{name}_ap_mm")).unwrap();
                let ml = rec.values(&format!("{name}_ml_mm")).unwrap();
                let carrying: Vec<usize> = (0..f.len()).filter(|&k| f[k] >= TRACK_MIN_N).collect();
                assert_eq!(track.len(), carrying.len(), "{name}");
                let verts = &scene
                    .inserts
                    .iter()
                    .find(|(n, _)| n == name)
                    .unwrap()
                    .1
                    .verts;
                for (p, &k) in track.iter().zip(&carrying) {
                    let q = frame_now.inverse_apply(&(p * 1e-3)) * 1e3;
                    assert!((q.x - ap[k]).abs() < 1e-6, "{name} row {k}: {q:?}");
                    assert!((q.z - side * ml[k]).abs() < 1e-6, "{name} row {k}: {q:?}");
                    let top = insert_top(verts, ap[k] * 1e-3, side * ml[k] * 1e-3).unwrap() * 1e3;
                    assert!((q.y - top - TRACK_LIFT_MM).abs() < 1e-6, "{name} row {k}");
                }
                let want = carrying.iter().position(|&k| k == row).map(|i| track[i]);
                assert_eq!(*at, want, "{name} at row {row}");
            }
        }
        assert!(scene.contact_tracks(None, 0).is_empty());
    }

    /// The gap painted on the inserts is each vertex's signed distance to the femoral
    /// component at the row's pose, as a brute force over every triangle of the component
    /// measures it (to 1e-9 mm; beyond 2 mm: none), each corner coloured by its vertex's gap;
    /// and it shows the physics: where the record loads a compartment, its closest vertex is
    /// inside the component by the contact law's penetration at the record's force (to
    /// 15 µm: the drawn meshes' faceting of the analytic surfaces).
    #[test]
    fn the_gap_on_the_insert_is_the_distance_to_the_component() {
        use super::super::gap::{gap_colour, gaps, GAP_MAX_MM};
        let (scene, rec) = shipped_run();
        assert_eq!(scene.components.len(), 1);
        assert_eq!(scene.gap_inserts.len(), 2);
        let sdf = &scene.components[0].sdf;
        let faces = sdf.mesh().faces.len() as u32;
        for row in [0, rec.rows.len() / 2, rec.rows.len() - 1] {
            let moved = scene
                .tibia_pose(Some(&rec), row)
                .compose(&scene.states[scene.tibia_body].inverse());
            let paint = scene.gap_paint(Some(&rec), row).unwrap();
            for (k, insert) in scene.gap_inserts.iter().enumerate() {
                let g = gaps(insert, &moved, &scene.components);
                let to_component = scene.components[0]
                    .world_from_sdf
                    .inverse()
                    .compose(&moved.compose(&insert.world_from_part));
                for (i, v) in insert.mesh.vertices.iter().enumerate().step_by(5) {
                    let p = to_component.apply(v);
                    let brute = (0..faces)
                        .map(|f| sdf.query_face(&p, f, false).sd * 1e3)
                        .min_by(|a, b| a.abs().total_cmp(&b.abs()))
                        .unwrap();
                    if brute.abs() <= GAP_MAX_MM - 1e-9 {
                        assert!(
                            (g[0][i] - brute).abs() < 1e-9,
                            "row {row} vertex {i}: {} against {brute}",
                            g[0][i]
                        );
                    } else if brute.abs() > GAP_MAX_MM + 1e-9 {
                        assert_eq!(g[0][i], f64::INFINITY, "row {row} vertex {i}: {brute}");
                    }
                }
                // each corner wears its vertex's colour
                let tris = &paint.parts[k].0[0];
                for (c, v) in tris
                    .chunks_exact(VERTEX_FLOATS)
                    .zip(insert.mesh.faces.iter().flatten())
                {
                    assert_eq!(&c[6..9], &gap_colour(g[0][*v as usize]), "row {row}");
                }
                let (name, least) = &paint.min_gap_mm[k];
                let f = rec.values(&format!("{name}_contact_N")).unwrap()[row];
                // the shipped contact law F = K δ^e (K 72 800 N/mm^2.5, e 2.5): its penetration
                // at the record's force; the drawn component's chords lie ≈ 9 µm inside the
                // analytic surface, so the drawn penetration is that much less
                let depth = (f / 72_800.0).powf(1.0 / 2.5);
                assert!(
                    (least + depth).abs() < 0.015,
                    "row {row} {name}: {f:.1} N gives {depth:.4} mm; drawn {least:.4} mm"
                );
            }
        }
    }

    /// A one-piece insert serves the contacts that sample it, each the vertices on its side
    /// of its plane: the shipped knee's two halves made one mesh, split by the sagittal plane
    /// as a one-piece model's contacts split it, come apart into exactly the halves again; an
    /// insert sampled whole is all its contact's; one sampled by none takes the side its name
    /// says. The shipped model's own contacts each sample their half whole.
    #[test]
    fn a_one_piece_insert_splits_into_its_compartments() {
        use genu_core::model::{builtin_mesh, ContactSide};
        let (medial, lateral) = (
            builtin_mesh("insert_medial").unwrap(),
            builtin_mesh("insert_lateral").unwrap(),
        );
        let mut whole = medial.clone();
        whole.append(&lateral);
        let side = |contact: &str, nz: f64| ContactSide {
            contact: contact.into(),
            sampled: "insert".into(),
            side: Some((Vec3::zeros(), Vec3::new(0.0, 0.0, nz))),
        };
        let sides = [side("medial", 1.0), side("lateral", -1.0)];
        let halves = compartments_of("insert", &whole, &sides);
        assert_eq!(halves.len(), 2);
        assert_eq!(halves[0].0, "medial");
        let n = medial.vertices.len();
        let want: Vec<bool> = (0..whole.vertices.len()).map(|i| i < n).collect();
        assert_eq!(halves[0].1, want);
        assert!(halves[1].1.iter().zip(&want).all(|(a, b)| a != b));
        let sampled_whole = [ContactSide {
            side: None,
            ..side("lateral", 1.0)
        }];
        let one = compartments_of("insert", &lateral, &sampled_whole);
        assert_eq!(one.len(), 1);
        assert_eq!(one[0].0, "lateral");
        assert!(one[0].1.iter().all(|&x| x));
        let by_name = compartments_of("insert_lateral", &lateral, &[]);
        assert_eq!((by_name[0].0.as_str(), by_name.len()), ("lateral", 1));
        let model = crate::source::Source::builtin()
            .model(&Default::default())
            .unwrap();
        let names: Vec<(&str, &str, bool)> = model
            .contact_sides
            .iter()
            .map(|c| (c.contact.as_str(), c.sampled.as_str(), c.side.is_some()))
            .collect();
        assert_eq!(
            names,
            [
                ("medial", "insert_medial", false),
                ("lateral", "insert_lateral", false)
            ]
        );
    }

    /// The binned insert top answers as the brute force over every vertex: on a grid of
    /// points over each insert of the shipped knee and beyond its edges.
    #[test]
    fn the_binned_insert_top_is_the_brute_force() {
        let (scene, _) = shipped_run();
        for (name, top) in &scene.inserts {
            let (mut on, mut off) = (0, 0);
            for a in -40..=40 {
                for b in -50..=50 {
                    let (x, z) = (a as f64 * 0.73e-3, b as f64 * 0.61e-3);
                    let want = insert_top(&top.verts, x, z);
                    assert_eq!(top.top(x, z), want, "{name} at ({x}, {z})");
                    if want.is_some() {
                        on += 1
                    } else {
                        off += 1
                    }
                }
            }
            assert!(on > 500 && off > 500, "{name}: {on} on, {off} off");
        }
    }

    /// 0.6 mm/N while the run's largest compartment force draws within 40 mm; beyond, the
    /// scale that draws that force exactly 40 mm long (the total is not a compartment).
    #[test]
    fn the_largest_arrow_stays_within_its_length() {
        assert_eq!(arrow_scale(None), 0.6);
        assert_eq!(
            arrow_scale(Some(&record(&[50.0, 60.0], &[20.0, 10.0]))),
            0.6
        );
        let r = record(&[50.0, 300.0], &[20.0, 120.0]);
        let s = arrow_scale(Some(&r));
        assert!((s * 300.0 - ARROW_MAX_MM).abs() < 1e-12, "{s}");
    }
}
