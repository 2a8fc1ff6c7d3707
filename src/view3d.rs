//! The 3D viewport: bones, femoral component, tray and insert halves posed at the flexion
//! cursor's angle, the ligament bundles as ribbons coloured by tension (slack grey → taut red
//! at 50 N and above), and a contact-force arrow per compartment (0.6 mm per N, along the
//! tibial axis). Drawn with wgpu into the viewport's own colour + depth texture (shaders in
//! `shaders/`), which egui shows as an image — so it renders the same in a window, in
//! `genu render` and in the offscreen tests (whose targets have no depth buffer).
//!
//! The scene is in the femur frame in millimetres (x anterior, y proximal, z medial for the
//! left knee). The tibial group is posed from the result row's Grood–Suntay coordinates.

use eframe::egui_wgpu::{self, wgpu};
use genu_core::analysis::jcs::{tibia_from_grood_suntay, Jcs};
use genu_core::force::{Attachment, Category};
use genu_core::geometry::mesh::TriMesh;
use genu_core::math::Vec3;
use genu_core::mech::Pose;
use genu_core::memo::WeakMemo;
use genu_core::model::{Model, Variation};
use genu_core::record::Record;
use nalgebra::{Matrix4, Point3, Vector3};

/// Camera presets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ViewPreset {
    /// From the lateral side (the sagittal plane).
    Sagittal,
    /// From the front (the coronal plane).
    Coronal,
}

impl ViewPreset {
    /// Parses `sagittal` / `coronal`.
    pub fn parse(s: &str) -> Option<ViewPreset> {
        match s {
            "sagittal" => Some(ViewPreset::Sagittal),
            "coronal" => Some(ViewPreset::Coronal),
            _ => None,
        }
    }
}

/// An orbit camera about a target point (mm, femur frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// Azimuth about the femoral long axis (rad); 0 looks from medial (+z).
    pub yaw: f32,
    /// Elevation (rad).
    pub pitch: f32,
    /// Distance from the target (mm).
    pub distance: f32,
    /// The point looked at (mm).
    pub target: [f32; 3],
}

impl Camera {
    /// A preset view of the left knee: sagittal from lateral (−z), coronal from anterior (+x).
    pub fn preset(v: ViewPreset, left: bool) -> Camera {
        let lateral = if left { std::f32::consts::PI } else { 0.0 };
        let yaw = match v {
            ViewPreset::Sagittal => lateral,
            ViewPreset::Coronal => std::f32::consts::FRAC_PI_2,
        };
        Camera {
            yaw,
            pitch: 0.12,
            distance: 640.0,
            target: [0.0, -70.0, 0.0],
        }
    }

    fn eye_dir(&self) -> Vector3<f32> {
        Vector3::new(
            self.pitch.cos() * self.yaw.sin(),
            self.pitch.sin(),
            self.pitch.cos() * self.yaw.cos(),
        )
    }

    /// Orbits by a drag of (dx, dy) points.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.01;
        self.pitch = (self.pitch + dy * 0.01).clamp(-1.5, 1.5);
    }

    /// Pans by a drag of (dx, dy) points.
    pub fn pan(&mut self, dx: f32, dy: f32) {
        let e = self.eye_dir();
        let right = Vector3::y().cross(&e).normalize();
        let up = e.cross(&right);
        let k = self.distance * 0.0015;
        let t = Vector3::from(self.target) - right * dx * k + up * dy * k;
        self.target = [t.x, t.y, t.z];
    }

    /// Zooms by a scroll of `dy` points (positive: closer).
    pub fn zoom(&mut self, dy: f32) {
        self.distance = (self.distance * (-dy * 0.002).exp()).clamp(60.0, 2000.0);
    }

    /// Pixels per millimetre at the target for a view `height_px` tall (the 30° field of view).
    pub fn pixels_per_mm(&self, height_px: u32) -> f64 {
        height_px as f64 / (2.0 * self.distance as f64 * 15f64.to_radians().tan())
    }

    /// The view-projection matrix (wgpu clip space, depth 0…1) and the view direction, both in
    /// the world, for a camera whose target and axes are in the femur frame `femur` (a model's
    /// world need not be its femur frame: one built from an OpenSim model has its origin at the
    /// hip).
    pub fn view_proj(&self, femur: &Pose, aspect: f32) -> (Matrix4<f32>, Vector3<f32>) {
        let r = femur.r.cast::<f32>();
        let o = (femur.p * 1e3).cast::<f32>();
        let target = Point3::from(r * Vector3::from(self.target) + o);
        let e = r * self.eye_dir();
        let eye = target + e * self.distance;
        let view = Matrix4::look_at_rh(&eye, &target, &(r * Vector3::y()));
        let proj = Matrix4::new_perspective(aspect, 30f32.to_radians(), 10.0, 5000.0);
        // OpenGL depth −1…1 → wgpu 0…1
        let gl_to_wgpu = Matrix4::new(
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0, 0.0, 1.0,
        );
        (gl_to_wgpu * proj * view, e)
    }
}

/// One ligament bundle for display: its name and path (body, COM-relative point).
struct Bundle {
    name: String,
    path: Vec<Attachment>,
}

/// Everything drawn, built from a model configuration.
pub struct Scene {
    /// The variation it was built for.
    pub variation: Variation,
    /// Fixed (femoral) parts' triangles (see [`PartTris`]).
    femur_parts: Vec<std::sync::Arc<PartTris>>,
    /// Tibial parts' triangles at the assembly pose.
    tibia_parts: Vec<std::sync::Arc<PartTris>>,
    tibia_body: usize,
    states: Vec<Pose>,
    femur_frame: Pose,
    tibia_offset: Pose,
    left: bool,
    bundles: Vec<Bundle>,
    /// Per contact: name and its insert's vertices in the tibia frame (for the arrow's base).
    inserts: Vec<(String, Vec<Vec3>)>,
}

fn colour_of(name: &str) -> [f32; 3] {
    if name.contains("insert") {
        [0.80, 0.84, 0.92]
    } else if name.contains("component") || name.contains("tray") {
        [0.62, 0.64, 0.68]
    } else {
        [0.86, 0.80, 0.66]
    }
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
                    .map(|p| p[0].len() / 27)
                    .sum::<usize>(),
            )
            .field(
                "tibia_triangles",
                &self
                    .tibia_parts
                    .iter()
                    .map(|p| p[0].len() / 27)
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
        let states: Vec<Pose> = model.assembly.iter().map(|s| s.pose).collect();
        let (mut femur_parts, mut tibia_parts) = (Vec::new(), Vec::new());
        let mut inserts = Vec::new();
        for part in model.parts.iter().filter(|p| p.shown) {
            let Some(mesh) = &part.mesh else { continue };
            let world = states[part.body].compose(&part.in_body);
            let out = if part.body == tibia_body {
                &mut tibia_parts
            } else {
                &mut femur_parts
            };
            out.push(part_tris(mesh, &world, colour_of(&part.name)));
            if part.name.contains("insert") {
                let side = if part.name.contains("medial") {
                    "medial"
                } else {
                    "lateral"
                };
                let to_tibia = model.tibia_frame.1.inverse().compose(&part.in_body);
                inserts.push((
                    side.to_string(),
                    mesh.vertices.iter().map(|v| to_tibia.apply(v)).collect(),
                ));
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
        Scene {
            variation: model.variation,
            femur_parts,
            tibia_parts,
            tibia_body,
            states,
            femur_frame,
            tibia_offset: model.tibia_frame.1,
            left: model.side == "left",
            bundles,
            inserts,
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

    /// The tibial group's motion from the assembly (mm units) and the coloured ribbons of the
    /// bundles and contact arrows at a row, as flat-shaded triangles (position, colour).
    pub fn frame(
        &self,
        rec: Option<&Record>,
        row: usize,
        view_dir: &Vector3<f32>,
    ) -> (Matrix4<f32>, Vec<f32>) {
        let now = self.tibia_pose(rec, row);
        let moved = now.compose(&self.states[self.tibia_body].inverse());
        let m = moved.r;
        let t = moved.p * 1e3;
        let model = Matrix4::new(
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
        );
        let value =
            |c: &str| rec.and_then(|r| r.index(c).and_then(|i| r.rows.get(row).and_then(|x| x[i])));
        let mut tris = Vec::new();
        let vd = Vec3::new(view_dir.x as f64, view_dir.y as f64, view_dir.z as f64);
        for b in &self.bundles {
            let force = value(&format!("{}_force_N", b.name)).unwrap_or(0.0);
            let pts: Vec<Vec3> = b
                .path
                .iter()
                .map(|a| if a.body == self.tibia_body { now.apply(&a.local) } else { self.states[a.body].apply(&a.local) } * 1e3)
                .collect();
            let colour = tension_colour(force);
            for w in pts.windows(2) {
                ribbon(&mut tris, &w[0], &w[1], &vd, 1.6, colour);
            }
        }
        let frame_now = now.compose(&self.tibia_offset);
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
            let y = verts
                .iter()
                .filter(|v| (v.x - x).powi(2) + (v.z - z).powi(2) < 1.5e-3f64.powi(2))
                .map(|v| v.y)
                .fold(f64::NEG_INFINITY, f64::max);
            if !y.is_finite() {
                continue;
            }
            let base = frame_now.apply(&Vec3::new(x, y, z)) * 1e3;
            let up = frame_now.r * Vec3::y();
            let len = 0.6 * f;
            let tip = base + up * len;
            let colour = if name == "medial" {
                [0.12, 0.47, 0.71]
            } else {
                [0.84, 0.15, 0.16]
            };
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

/// Vertex clustering cell of the coarse level of detail (mm): drawn while a millimetre is
/// at most [`COARSE_MAX_PX_PER_MM`] pixels, where its facets are a pixel or two.
pub const COARSE_CELL_MM: f64 = 2.0;
/// The coarse level is drawn up to this many pixels per millimetre (the default views show
/// ≈ 1; zoomed in, the full meshes are drawn).
pub const COARSE_MAX_PX_PER_MM: f64 = 1.25;

/// A display simplification by vertex clustering: vertices in one `cell`-sized cube (in the
/// vertices' units) merge at their mean, triangles whose corners fell together are dropped, as
/// are repeats.
/// For drawing only (a software rasterizer pays per triangle: the femoral component's 25 600
/// triangles cover a few thousand pixels in the default view); the physics uses the meshes
/// as they are. Deterministic: clusters are numbered in vertex order.
pub fn cluster(verts: &[Vec3], faces: &[[u32; 3]], cell: f64) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    use std::collections::{HashMap, HashSet};
    let mut index: HashMap<[i64; 3], u32> = HashMap::new();
    let mut sums: Vec<(Vec3, f64)> = Vec::new();
    let of: Vec<u32> = verts
        .iter()
        .map(|v| {
            let key = [
                (v.x / cell).floor() as i64,
                (v.y / cell).floor() as i64,
                (v.z / cell).floor() as i64,
            ];
            let k = *index.entry(key).or_insert_with(|| {
                sums.push((Vec3::zeros(), 0.0));
                (sums.len() - 1) as u32
            });
            sums[k as usize].0 += v;
            sums[k as usize].1 += 1.0;
            k
        })
        .collect();
    let merged: Vec<Vec3> = sums.iter().map(|(s, n)| s / *n).collect();
    let mut seen = HashSet::new();
    let mut out = Vec::new();
    for f in faces {
        let g = f.map(|i| of[i as usize]);
        if g[0] == g[1] || g[1] == g[2] || g[0] == g[2] {
            continue;
        }
        let mut key = g;
        key.sort_unstable();
        if seen.insert(key) {
            out.push(g);
        }
    }
    (merged, out)
}

/// A part's triangles for drawing: position, normal, colour (mm), 9 floats per vertex, per
/// level of detail (the mesh, then its [`COARSE_CELL_MM`] clustering).
pub type PartTris = [Vec<f32>; 2];

/// A part's triangles placed at `world`, made once per mesh, pose and colour: every
/// re-simulation builds a scene, and its femoral side is the same for every variation (the
/// femoral component alone is 25 600 triangles).
fn part_tris(
    mesh: &std::sync::Arc<TriMesh>,
    world: &Pose,
    c: [f32; 3],
) -> std::sync::Arc<PartTris> {
    use std::sync::Arc;
    // the newest few: the fixed parts stay, the tibial ones change with each variation
    static MEMO: WeakMemo<TriMesh, ([u64; 12], [u32; 3]), Arc<PartTris>> = WeakMemo::new(16);
    let mut key = ([0; 12], c.map(f32::to_bits));
    for (k, v) in world.r.iter().chain(world.p.iter()).enumerate() {
        key.0[k] = v.to_bits();
    }
    MEMO.get(mesh, key, || Arc::new(posed_tris(mesh, world, c)))
}

/// A mesh's triangles placed at `world`, per level of detail (see [`PartTris`]).
fn posed_tris(mesh: &std::sync::Arc<TriMesh>, world: &Pose, c: [f32; 3]) -> PartTris {
    let coarse = coarse_mesh(mesh);
    let mut tris: PartTris = [Vec::new(), Vec::new()];
    for (lod, (verts, faces)) in [(&mesh.vertices, &mesh.faces), (&coarse.0, &coarse.1)]
        .into_iter()
        .enumerate()
    {
        tris[lod].reserve(faces.len() * 27);
        for f in faces {
            let [a, b, d] = f.map(|i| world.apply(&verts[i as usize]) * 1e3);
            let n = (b - a)
                .cross(&(d - a))
                .try_normalize(1e-12)
                .unwrap_or_else(Vec3::y);
            for v in [a, b, d] {
                tris[lod].extend_from_slice(&[
                    v.x as f32, v.y as f32, v.z as f32, n.x as f32, n.y as f32, n.z as f32, c[0],
                    c[1], c[2],
                ]);
            }
        }
    }
    tris
}

/// A mesh's vertices and triangles.
type Coarse = (Vec<Vec3>, Vec<[u32; 3]>);

/// A mesh's coarse level of detail (its own frame, m), clustered once per mesh: every
/// re-simulation builds a scene, and the built-in meshes are shared between them.
fn coarse_mesh(mesh: &std::sync::Arc<TriMesh>) -> std::sync::Arc<Coarse> {
    static MEMO: WeakMemo<TriMesh, (), std::sync::Arc<Coarse>> = WeakMemo::new(usize::MAX);
    MEMO.get(mesh, (), || {
        std::sync::Arc::new(cluster(&mesh.vertices, &mesh.faces, COARSE_CELL_MM * 1e-3))
    })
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

/// The shaders, as compiled into the binary (tests validate them with naga).
pub const MESH_WGSL: &str = include_str!("../shaders/mesh.wgsl");
/// See [`MESH_WGSL`].
pub const LINES_WGSL: &str = include_str!("../shaders/lines.wgsl");

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

fn bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_ne_bytes()).collect()
}

fn mat_bytes(m: &Matrix4<f32>) -> Vec<f32> {
    m.as_slice().to_vec() // column-major, as WGSL expects
}

/// The GPU side: pipelines, buffers and the target textures.
struct Gpu {
    mesh_pipeline: wgpu::RenderPipeline,
    flat_pipeline: wgpu::RenderPipeline,
    femur_uniform: wgpu::Buffer,
    tibia_uniform: wgpu::Buffer,
    flat_uniform: wgpu::Buffer,
    femur_group: wgpu::BindGroup,
    tibia_group: wgpu::BindGroup,
    flat_group: wgpu::BindGroup,
    /// The meshes of the scene drawn last (uploaded again only for another scene).
    meshes: Option<Meshes>,
    flat_vb: Option<(wgpu::Buffer, u64)>,
    target: Option<Target>,
}

/// A scene's vertex buffers, per level of detail.
struct Meshes {
    scene: std::sync::Arc<Scene>,
    femur_vb: [wgpu::Buffer; 2],
    tibia_vb: [wgpu::Buffer; 2],
    femur_counts: [u32; 2],
    tibia_counts: [u32; 2],
}

struct Target {
    size: [u32; 2],
    color: wgpu::Texture,
    depth: wgpu::Texture,
    id: egui::TextureId,
}

fn uniform_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("genu view uniforms"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    })
}

/// A triangle pipeline; `overlay` draws over everything (no depth test, no depth write).
fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    source: &str,
    attributes: &[wgpu::VertexAttribute],
    stride: u64,
    label: &str,
    overlay: bool,
) -> wgpu::RenderPipeline {
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    });
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(&pl),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: stride,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes,
            })],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(!overlay),
            depth_compare: Some(if overlay {
                wgpu::CompareFunction::Always
            } else {
                wgpu::CompareFunction::LessEqual
            }),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOR_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A buffer sized for `data` (written separately), at least 16 bytes.
fn buffer(
    device: &wgpu::Device,
    data: &[u8],
    usage: wgpu::BufferUsages,
    label: &str,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: (data.len() as u64).max(16),
        usage: usage | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

impl Gpu {
    fn new(rs: &egui_wgpu::RenderState) -> Gpu {
        let device = &rs.device;
        let layout = uniform_layout(device);
        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x3];
        let flat_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let mesh_pipeline = pipeline(
            device,
            &layout,
            MESH_WGSL,
            &mesh_attrs,
            36,
            "genu mesh",
            false,
        );
        // bundles and arrows stay visible through the implant and bones
        let flat_pipeline = pipeline(
            device,
            &layout,
            LINES_WGSL,
            &flat_attrs,
            24,
            "genu lines",
            true,
        );
        let uni = |label| buffer(device, &[0u8; 144], wgpu::BufferUsages::UNIFORM, label);
        let (femur_uniform, tibia_uniform, flat_uniform) = (
            uni("femur uniforms"),
            uni("tibia uniforms"),
            uni("line uniforms"),
        );
        let group = |b: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: b.as_entire_binding(),
                }],
            })
        };
        let (femur_group, tibia_group, flat_group) = (
            group(&femur_uniform),
            group(&tibia_uniform),
            group(&flat_uniform),
        );
        Gpu {
            mesh_pipeline,
            flat_pipeline,
            femur_uniform,
            tibia_uniform,
            flat_uniform,
            femur_group,
            tibia_group,
            flat_group,
            meshes: None,
            flat_vb: None,
            target: None,
        }
    }

    /// Uploads a scene's meshes unless they are the ones drawn last; the femoral side, the
    /// same for every implant variation, is kept when its triangles are unchanged.
    fn upload_meshes(&mut self, rs: &egui_wgpu::RenderState, scene: &std::sync::Arc<Scene>) {
        if self
            .meshes
            .as_ref()
            .is_some_and(|m| std::sync::Arc::ptr_eq(&m.scene, scene))
        {
            return;
        }
        let upload = |parts: &[std::sync::Arc<PartTris>], label: &str| {
            let up = |lod: usize| {
                let b: Vec<u8> = parts.iter().flat_map(|p| bytes(&p[lod])).collect();
                let vb = buffer(&rs.device, &b, wgpu::BufferUsages::VERTEX, label);
                rs.queue.write_buffer(&vb, 0, &b);
                (vb, (b.len() / 36) as u32)
            };
            let ((v0, n0), (v1, n1)) = (up(0), up(1));
            ([v0, v1], [n0, n1])
        };
        let same = |a: &[std::sync::Arc<PartTris>], b: &[std::sync::Arc<PartTris>]| {
            a.len() == b.len() && a.iter().zip(b).all(|(x, y)| std::sync::Arc::ptr_eq(x, y))
        };
        let old = self.meshes.take();
        let (femur_vb, femur_counts) = match old {
            Some(m) if same(&m.scene.femur_parts, &scene.femur_parts) => {
                (m.femur_vb, m.femur_counts)
            }
            _ => upload(&scene.femur_parts, "femur vertices"),
        };
        let (tibia_vb, tibia_counts) = upload(&scene.tibia_parts, "tibia vertices");
        self.meshes = Some(Meshes {
            scene: scene.clone(),
            femur_vb,
            tibia_vb,
            femur_counts,
            tibia_counts,
        });
    }

    fn target(&mut self, rs: &egui_wgpu::RenderState, size: [u32; 2]) -> &Target {
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            if let Some(old) = self.target.take() {
                rs.renderer.write().free_texture(&old.id);
            }
            let tex = |format, usage, label| {
                rs.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: size[0],
                        height: size[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let color = tex(
                COLOR_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                "genu view colour",
            );
            let depth = tex(
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
                "genu view depth",
            );
            let id = rs.renderer.write().register_native_texture(
                &rs.device,
                &color.create_view(&Default::default()),
                wgpu::FilterMode::Linear,
            );
            self.target = Some(Target {
                size,
                color,
                depth,
                id,
            });
        }
        self.target.as_ref().expect("target just made")
    }

    #[allow(clippy::too_many_arguments)]
    fn render(
        &mut self,
        rs: &egui_wgpu::RenderState,
        scene: &std::sync::Arc<Scene>,
        size: [u32; 2],
        view_proj: &Matrix4<f32>,
        view_dir: &Vector3<f32>,
        tibia_model: &Matrix4<f32>,
        flat: &[f32],
        lod: usize,
    ) -> egui::TextureId {
        let light = [view_dir.x + 0.3, view_dir.y + 0.6, view_dir.z, 0.35];
        let write = |b: &wgpu::Buffer, model: &Matrix4<f32>| {
            let mut u = mat_bytes(view_proj);
            u.extend(mat_bytes(model));
            u.extend_from_slice(&light);
            rs.queue.write_buffer(b, 0, &bytes(&u));
        };
        write(&self.femur_uniform, &Matrix4::identity());
        write(&self.tibia_uniform, tibia_model);
        write(&self.flat_uniform, &Matrix4::identity());
        let fb = bytes(flat);
        if self
            .flat_vb
            .as_ref()
            .is_none_or(|(_, cap)| *cap < fb.len() as u64)
        {
            let cap = (fb.len() as u64).next_power_of_two().max(4096);
            self.flat_vb = Some((
                rs.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("genu ribbons"),
                    size: cap,
                    usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                cap,
            ));
        }
        rs.queue
            .write_buffer(&self.flat_vb.as_ref().expect("just made").0, 0, &fb);
        let flat_count = (flat.len() / 6) as u32;
        self.upload_meshes(rs, scene);
        let target = self.target(rs, size);
        let (cv, dv) = (
            target.color.create_view(&Default::default()),
            target.depth.create_view(&Default::default()),
        );
        let id = target.id;
        let flat_vb = &self.flat_vb.as_ref().expect("just made").0;
        let meshes = self.meshes.as_ref().expect("meshes just uploaded");
        let mut enc = rs
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("genu view"),
            });
        {
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("genu view"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &cv,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: 0.97,
                            g: 0.97,
                            b: 0.97,
                            a: 1.0,
                        }),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &dv,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.mesh_pipeline);
            pass.set_bind_group(0, &self.femur_group, &[]);
            pass.set_vertex_buffer(0, meshes.femur_vb[lod].slice(..));
            pass.draw(0..meshes.femur_counts[lod], 0..1);
            pass.set_bind_group(0, &self.tibia_group, &[]);
            pass.set_vertex_buffer(0, meshes.tibia_vb[lod].slice(..));
            pass.draw(0..meshes.tibia_counts[lod], 0..1);
            if flat_count > 0 {
                pass.set_pipeline(&self.flat_pipeline);
                pass.set_bind_group(0, &self.flat_group, &[]);
                pass.set_vertex_buffer(0, flat_vb.slice(..));
                pass.draw(0..flat_count, 0..1);
            }
        }
        rs.queue.submit([enc.finish()]);
        id
    }
}

/// At most this often a new result alone is drawn in a window's 3D view.
const RESULT_INTERVAL: std::time::Duration = std::time::Duration::from_millis(100);

/// Whether a window's 3D view keeps its texture for a new result (`only_result`: nothing else
/// changed), and how long until it draws it: not in the frame that brings the result
/// (`fresh`; the next frame, [`Duration::ZERO`](std::time::Duration::ZERO)), nor sooner
/// than [`RESULT_INTERVAL`] after the last redraw (`since_drawn`). `None`: draw now.
fn hold_result(
    only_result: bool,
    fresh: bool,
    since_drawn: Option<std::time::Duration>,
) -> Option<std::time::Duration> {
    if !only_result {
        return None;
    }
    if fresh {
        return Some(std::time::Duration::ZERO);
    }
    since_drawn
        .map(|s| RESULT_INTERVAL.saturating_sub(s))
        .filter(|w| !w.is_zero())
}

/// The viewport's state in the app.
pub struct Viewport3d {
    /// Camera.
    pub camera: Camera,
    /// Whether the flexion animates.
    pub playing: bool,
    gpu: Option<Gpu>,
    /// What the texture shows (camera, cursor, result, size): an unchanged view is not drawn
    /// again (a software rasterizer pays for every frame).
    drawn: Option<(Camera, usize, usize, [u32; 2])>,
    /// When the texture was last drawn.
    drawn_at: Option<std::time::Instant>,
    /// Draw a new result (and its configuration's scene) at most every 100 ms (in a window;
    /// offscreen renders draw each).
    pub throttle_results: bool,
    /// The last new result seen while throttled (its table's address): drawn from the frame
    /// after.
    seen_result: Option<usize>,
}

impl Default for Viewport3d {
    fn default() -> Self {
        Viewport3d {
            camera: Camera::preset(ViewPreset::Sagittal, true),
            playing: false,
            gpu: None,
            drawn: None,
            drawn_at: None,
            throttle_results: false,
            seen_result: None,
        }
    }
}

impl Viewport3d {
    /// A viewport; `throttle` draws a new result at most every 100 ms, and not in the frame
    /// that brings it (for a window).
    pub fn throttled(throttle: bool) -> Viewport3d {
        Viewport3d {
            throttle_results: throttle,
            ..Default::default()
        }
    }

    /// Shows a configuration's scene posed at the result row whose flexion is nearest to
    /// `cursor_deg` (the plots' cursor); handles orbit (drag), pan (right or middle drag) and
    /// zoom (scroll). Returns the view's screen rectangle.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        rs: Option<&egui_wgpu::RenderState>,
        scene: &std::sync::Arc<Scene>,
        rec: &Record,
        cursor_deg: f64,
        height: f32,
    ) -> Option<egui::Rect> {
        let Some(rs) = rs else {
            ui.label("The 3D view needs the wgpu renderer.");
            return None;
        };
        let gpu = self.gpu.get_or_insert_with(|| Gpu::new(rs));
        let row = rec
            .index("flexion_deg")
            .and_then(|i| {
                rec.rows
                    .iter()
                    .enumerate()
                    .filter_map(|(k, x)| x[i].map(|v| (k, (v - cursor_deg).abs())))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(k, _)| k)
            })
            .unwrap_or(0);
        let size_pt = egui::vec2(ui.available_width(), height);
        let ppp = ui.ctx().pixels_per_point();
        let size_px = [
            (size_pt.x * ppp).round().max(16.0) as u32,
            (size_pt.y * ppp).round().max(16.0) as u32,
        ];
        // keyed by the cursor, not the row: a new result can put another row nearest to it
        let key = (
            self.camera,
            cursor_deg.to_bits() as usize,
            rec as *const Record as usize,
            size_px,
        );
        // A new result alone (same camera, row and size; its scene may be another
        // configuration's) is drawn at most every 100 ms: while a slider is dragged results
        // arrive every few tens of ms, and on a software rasterizer each redraw costs a frame's
        // worth of time. The last one is always drawn. And never in the frame that brings it:
        // that frame shows it in the plots, sooner by the redraw (8–30 ms on llvmpipe); the
        // view follows a frame later.
        let only_result = self.throttle_results
            && self
                .drawn
                .is_some_and(|d| (d.0, d.1, d.3) == (key.0, key.1, key.3) && d.2 != key.2);
        let fresh = only_result && self.seen_result != Some(key.2);
        if only_result {
            self.seen_result = Some(key.2);
        }
        let held = hold_result(only_result, fresh, self.drawn_at.map(|t| t.elapsed()));
        if let Some(w) = held {
            ui.ctx().request_repaint_after(w);
        }
        let throttled = held.is_some();
        let id = match (&gpu.target, self.drawn == Some(key) || throttled) {
            (Some(t), true) => t.id,
            _ => {
                self.drawn_at = Some(std::time::Instant::now());
                let (view_proj, view_dir) = self
                    .camera
                    .view_proj(&scene.femur_frame, size_px[0] as f32 / size_px[1] as f32);
                let (tibia_model, flat) = scene.frame(Some(rec), row, &view_dir);
                self.drawn = Some(key);
                // the coarse meshes while a millimetre is a pixel or so (the default views)
                let lod =
                    usize::from(self.camera.pixels_per_mm(size_px[1]) <= COARSE_MAX_PX_PER_MM);
                gpu.render(
                    rs,
                    scene,
                    size_px,
                    &view_proj,
                    &view_dir,
                    &tibia_model,
                    &flat,
                    lod,
                )
            }
        };
        let image = egui::Image::new(egui::load::SizedTexture::new(id, size_pt))
            .sense(egui::Sense::click_and_drag())
            .alt_text("3D view of the knee");
        let resp = ui.add(image);
        if resp.dragged_by(egui::PointerButton::Primary) {
            let d = resp.drag_delta();
            self.camera.orbit(d.x, d.y);
        } else if resp.dragged_by(egui::PointerButton::Secondary)
            || resp.dragged_by(egui::PointerButton::Middle)
        {
            let d = resp.drag_delta();
            self.camera.pan(d.x, d.y);
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.camera.zoom(scroll);
            }
        }
        Some(resp.rect)
    }
}

#[cfg(test)]
mod tests {

    /// The camera's target and view presets are in the femur frame: a model whose world has
    /// the femur frame elsewhere (an OpenSim model's origin is at the hip) and turned shows its
    /// knee the same, and the ribbons face the same eye.
    #[test]
    fn the_camera_frames_the_femur_frame_wherever_the_world_puts_it() {
        let cam = Camera::preset(ViewPreset::Coronal, false);
        let (a, da) = cam.view_proj(&Pose::identity(), 1.5);
        let femur = Pose {
            r: genu_core::math::exp_so3(&Vec3::new(0.1, 0.3, -0.2)),
            p: Vec3::new(-0.006, -0.427, -0.001),
        };
        let (b, db) = cam.view_proj(&femur, 1.5);
        for q in [[0.0, 0.0, 0.0], [10.0, -70.0, 5.0], [-20.0, -200.0, 30.0]] {
            let local = Vec3::new(q[0], q[1], q[2]);
            let world = femur.apply(&(local * 1e-3)) * 1e3;
            let (pa, pb) = (
                a * nalgebra::Vector4::new(q[0] as f32, q[1] as f32, q[2] as f32, 1.0),
                b * nalgebra::Vector4::new(world.x as f32, world.y as f32, world.z as f32, 1.0),
            );
            let (sa, sb) = (pa.xyz() / pa.w, pb.xyz() / pb.w);
            assert!((sa - sb).norm() < 1e-4, "{q:?}: {sa:?} against {sb:?}");
        }
        let turned = femur.r.cast::<f32>() * da;
        assert!((turned - db).norm() < 1e-6);
    }
    use super::*;
    use std::time::Duration;

    /// In a window a new result is never drawn in the frame that brings it (the plots show it
    /// there first), then at most every 100 ms; anything else that changed the view (camera,
    /// cursor, size: `only_result` false) draws at once.
    #[test]
    fn a_new_result_waits_a_frame_then_the_interval() {
        let ms = Duration::from_millis;
        // the frame bringing it: the next frame, even long after the last redraw
        assert_eq!(hold_result(true, true, Some(ms(500))), Some(Duration::ZERO));
        assert_eq!(hold_result(true, true, None), Some(Duration::ZERO));
        // the frames after: the rest of the interval, then drawn
        assert_eq!(hold_result(true, false, Some(ms(30))), Some(ms(70)));
        assert_eq!(hold_result(true, false, Some(ms(100))), None);
        assert_eq!(hold_result(true, false, None), None);
        // the camera moved (or nothing is throttled): drawn now
        assert_eq!(hold_result(false, true, Some(ms(5))), None);
        assert_eq!(hold_result(false, false, Some(ms(5))), None);
    }
}
