//! The GPU side of the 3D view: the shaders, pipelines, vertex buffers and the colour and
//! depth targets the scene is drawn into (wgpu; the same in a window, in `genu render` and
//! in the offscreen tests).

use super::lod::PartTris;
use super::scene::Scene;
use eframe::egui_wgpu::{self, wgpu};
use nalgebra::{Matrix4, Vector3};

/// The shaders, as compiled into the binary (tests validate them with naga).
pub const MESH_WGSL: &str = include_str!("../../shaders/mesh.wgsl");
/// See [`MESH_WGSL`].
pub const LINES_WGSL: &str = include_str!("../../shaders/lines.wgsl");

const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// A mesh vertex's bytes ([`super::lod::VERTEX_FLOATS`] floats).
const VERTEX_BYTES: u64 = 4 * super::lod::VERTEX_FLOATS as u64;
/// The mesh shader's uniforms: two matrices and three vectors.
const UNIFORM_BYTES: usize = 4 * (16 + 16 + 4 + 4 + 4);
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

fn bytes(v: &[f32]) -> Vec<u8> {
    bytemuck::cast_slice(v).to_vec()
}

fn mat_bytes(m: &Matrix4<f32>) -> Vec<f32> {
    m.as_slice().to_vec() // column-major, as WGSL expects
}

/// The GPU side: pipelines, buffers and the target textures.
pub(crate) struct Gpu {
    /// The pipelines with one sample a pixel, and with [`Gpu::msaa`] samples where the
    /// adapter can multisample.
    pipelines: Pipelines,
    msaa_pipelines: Option<Pipelines>,
    /// The samples a pixel of the antialiased view (1 where the adapter cannot multisample
    /// the view's formats).
    msaa: u32,
    /// The uniforms' layout (each part has its own uniforms: its model matrix).
    layout: wgpu::BindGroupLayout,
    flat_uniform: wgpu::Buffer,
    flat_group: wgpu::BindGroup,
    /// The meshes of the scene drawn last (uploaded again only for another scene).
    meshes: Option<Meshes>,
    flat_vb: Option<(wgpu::Buffer, u64)>,
    target: Option<Target>,
}

/// The view's three pipelines for one sample count.
struct Pipelines {
    mesh: wgpu::RenderPipeline,
    /// The meshes blended over what is drawn (the see-through insert): depth tested, not
    /// written.
    translucent: wgpu::RenderPipeline,
    /// Bundles, arrows and tracks over everything.
    flat: wgpu::RenderPipeline,
}

/// Samples a pixel of the antialiased view, where the adapter can.
const MSAA_SAMPLES: u32 = 4;

/// One frame of the 3D view: its size (px), camera, the tibial group's model matrix, the
/// flat geometry (bundles, arrows) and the level of detail.
pub(crate) struct View {
    /// Target size in pixels.
    pub size: [u32; 2],
    /// Projection × view.
    pub view_proj: Matrix4<f32>,
    /// Viewing direction (femur frame).
    pub view_dir: Vector3<f32>,
    /// The tibial parts' model matrix.
    pub tibia_model: Matrix4<f32>,
    /// Flat triangles (position, colour), drawn over the meshes.
    pub flat: Vec<f32>,
    /// 0: the meshes; 1: their coarse copies.
    pub lod: usize,
    /// Whether the femoral parts are drawn (the axial view looks down on the insert without).
    pub femoral: bool,
    /// The inserts' opacity (1: opaque; less: blended over what lies behind them).
    pub insert_opacity: f32,
    /// Multisampled (the view at rest; while it moves, one sample a pixel).
    pub antialias: bool,
    /// The inserts' triangles drawn instead of the scene's (painted by their gap to the
    /// femoral component), in the scene's order; none: the scene's.
    pub inserts: Option<Vec<(std::sync::Arc<PartTris>, Matrix4<f32>)>>,
}

/// One part's vertex buffers and vertex counts, per level of detail, and its uniforms.
struct PartBuffers {
    tris: std::sync::Arc<PartTris>,
    vb: [wgpu::Buffer; 2],
    counts: [u32; 2],
    /// Where the scene puts it (its group's frame from the part's, mm).
    placed: Matrix4<f32>,
    uniform: wgpu::Buffer,
    group: wgpu::BindGroup,
}

/// A scene's vertex buffers: the femoral parts, the tibial ones but the inserts, the inserts
/// (the scene's or the ones drawn instead).
struct Meshes {
    scene: std::sync::Arc<Scene>,
    femur: Vec<PartBuffers>,
    tibia: Vec<PartBuffers>,
    insert: Vec<PartBuffers>,
}

struct Target {
    size: [u32; 2],
    color: wgpu::Texture,
    depth: wgpu::Texture,
    /// The multisampled colour and depth, resolved into `color` (none without multisampling).
    msaa: Option<(wgpu::Texture, wgpu::Texture)>,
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

/// How a pipeline treats depth and colour.
#[derive(Clone, Copy, PartialEq)]
enum Blend {
    /// Depth tested and written, colour replaced.
    Opaque,
    /// Depth tested, not written; colour blended by its alpha.
    Translucent,
    /// Over everything: no depth test, no depth write.
    Overlay,
}

/// A triangle pipeline drawing into targets of `samples` samples a pixel.
#[allow(clippy::too_many_arguments)]
fn pipeline(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    source: &str,
    attributes: &[wgpu::VertexAttribute],
    stride: u64,
    label: &str,
    mode: Blend,
    samples: u32,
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
            depth_write_enabled: Some(mode == Blend::Opaque),
            depth_compare: Some(if mode == Blend::Overlay {
                wgpu::CompareFunction::Always
            } else {
                wgpu::CompareFunction::LessEqual
            }),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState {
            count: samples,
            ..Default::default()
        },
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOR_FORMAT,
                blend: (mode == Blend::Translucent).then_some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// A bind group of one uniform buffer.
fn uniform_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    b: &wgpu::Buffer,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout,
        entries: &[wgpu::BindGroupEntry {
            binding: 0,
            resource: b.as_entire_binding(),
        }],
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
    pub(crate) fn new(rs: &egui_wgpu::RenderState) -> Gpu {
        let device = &rs.device;
        let layout = uniform_layout(device);
        let mesh_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x4];
        let flat_attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        // multisampling where the adapter can for both of the view's formats
        let can = |f: wgpu::TextureFormat| {
            rs.adapter
                .get_texture_format_features(f)
                .flags
                .sample_count_supported(MSAA_SAMPLES)
        };
        let msaa = if can(COLOR_FORMAT) && can(DEPTH_FORMAT) {
            MSAA_SAMPLES
        } else {
            1
        };
        let make = |samples: u32| Pipelines {
            mesh: pipeline(
                device,
                &layout,
                MESH_WGSL,
                &mesh_attrs,
                VERTEX_BYTES,
                "genu mesh",
                Blend::Opaque,
                samples,
            ),
            translucent: pipeline(
                device,
                &layout,
                MESH_WGSL,
                &mesh_attrs,
                VERTEX_BYTES,
                "genu see-through mesh",
                Blend::Translucent,
                samples,
            ),
            // bundles and arrows stay visible through the implant and bones
            flat: pipeline(
                device,
                &layout,
                LINES_WGSL,
                &flat_attrs,
                24,
                "genu lines",
                Blend::Overlay,
                samples,
            ),
        };
        let (pipelines, msaa_pipelines) = (make(1), (msaa > 1).then(|| make(msaa)));
        let flat_uniform = buffer(
            device,
            &[0u8; UNIFORM_BYTES],
            wgpu::BufferUsages::UNIFORM,
            "line uniforms",
        );
        let flat_group = uniform_group(device, &layout, &flat_uniform);
        Gpu {
            pipelines,
            msaa_pipelines,
            msaa,
            layout,
            flat_uniform,
            flat_group,
            meshes: None,
            flat_vb: None,
            target: None,
        }
    }

    /// Uploads a scene's meshes, `inserts` (or the scene's own) for its inserts, unless they
    /// are the ones drawn last; a part whose triangles the last scene had too (the bones, the
    /// femoral side: the same for every implant variation) keeps its buffers.
    pub(crate) fn upload_meshes(
        &mut self,
        rs: &egui_wgpu::RenderState,
        scene: &std::sync::Arc<Scene>,
        inserts: Option<&[(std::sync::Arc<PartTris>, Matrix4<f32>)]>,
    ) {
        let inserts = inserts.unwrap_or(&scene.insert_parts);
        if self.meshes.as_ref().is_some_and(|m| {
            std::sync::Arc::ptr_eq(&m.scene, scene)
                && m.insert.len() == inserts.len()
                && m.insert
                    .iter()
                    .zip(inserts)
                    .all(|(b, p)| std::sync::Arc::ptr_eq(&b.tris, &p.0))
        }) {
            return;
        }
        let mut old: Vec<PartBuffers> = self
            .meshes
            .take()
            .map(|m| m.femur.into_iter().chain(m.tibia).chain(m.insert).collect())
            .unwrap_or_default();
        let layout = &self.layout;
        let mut group = |parts: &[(std::sync::Arc<PartTris>, Matrix4<f32>)],
                         label: &str|
         -> Vec<PartBuffers> {
            parts
                .iter()
                .map(|(p, placed)| {
                    if let Some(i) = old.iter().position(|b| std::sync::Arc::ptr_eq(&b.tris, p)) {
                        let mut b = old.swap_remove(i);
                        b.placed = *placed;
                        return b;
                    }
                    let up = |lod: usize| {
                        let b: &[u8] = bytemuck::cast_slice(&p[lod]);
                        let vb = buffer(&rs.device, b, wgpu::BufferUsages::VERTEX, label);
                        rs.queue.write_buffer(&vb, 0, b);
                        (vb, (b.len() as u64 / VERTEX_BYTES) as u32)
                    };
                    let ((v0, n0), (v1, n1)) = (up(0), up(1));
                    let uniform = buffer(
                        &rs.device,
                        &[0u8; UNIFORM_BYTES],
                        wgpu::BufferUsages::UNIFORM,
                        "part uniforms",
                    );
                    let group = uniform_group(&rs.device, layout, &uniform);
                    PartBuffers {
                        tris: p.clone(),
                        vb: [v0, v1],
                        counts: [n0, n1],
                        placed: *placed,
                        uniform,
                        group,
                    }
                })
                .collect()
        };
        let femur = group(&scene.femur_parts, "femur vertices");
        let tibia = group(&scene.tibia_parts, "tibia vertices");
        let insert = group(inserts, "insert vertices");
        self.meshes = Some(Meshes {
            scene: scene.clone(),
            femur,
            tibia,
            insert,
        });
    }

    fn target(&mut self, rs: &egui_wgpu::RenderState, size: [u32; 2]) -> &Target {
        if self.target.as_ref().is_none_or(|t| t.size != size) {
            if let Some(old) = self.target.take() {
                rs.renderer.write().free_texture(&old.id);
            }
            let tex = |format, usage, label, samples| {
                rs.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width: size[0],
                        height: size[1],
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: samples,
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
                1,
            );
            let depth = tex(
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
                "genu view depth",
                1,
            );
            let msaa = (self.msaa > 1).then(|| {
                (
                    tex(
                        COLOR_FORMAT,
                        wgpu::TextureUsages::RENDER_ATTACHMENT,
                        "genu view colour, multisampled",
                        self.msaa,
                    ),
                    tex(
                        DEPTH_FORMAT,
                        wgpu::TextureUsages::RENDER_ATTACHMENT,
                        "genu view depth, multisampled",
                        self.msaa,
                    ),
                )
            });
            let id = rs.renderer.write().register_native_texture(
                &rs.device,
                &color.create_view(&Default::default()),
                wgpu::FilterMode::Linear,
            );
            self.target = Some(Target {
                size,
                color,
                depth,
                msaa,
                id,
            });
        }
        self.target.as_ref().expect("target just made")
    }

    /// The texture drawn last, if any.
    pub(crate) fn drawn_texture(&self) -> Option<egui::TextureId> {
        self.target.as_ref().map(|t| t.id)
    }

    /// Draws `scene` as `view` says into the target (made or resized to `view.size`).
    pub(crate) fn render(
        &mut self,
        rs: &egui_wgpu::RenderState,
        scene: &std::sync::Arc<Scene>,
        view: &View,
    ) -> egui::TextureId {
        let View {
            size,
            view_proj,
            view_dir,
            tibia_model,
            flat,
            lod,
            femoral,
            insert_opacity,
            antialias,
            inserts,
        } = view;
        let (size, lod, femoral) = (*size, *lod, *femoral);
        // the key light above the viewer's shoulder, the fill from the viewer
        let light = [view_dir.x + 0.3, view_dir.y + 0.6, view_dir.z, 0.30];
        let eye = [view_dir.x, view_dir.y, view_dir.z, 0.35];
        let write = |b: &wgpu::Buffer, model: &Matrix4<f32>, opacity: f32| {
            let mut u = mat_bytes(view_proj);
            u.extend(mat_bytes(model));
            u.extend_from_slice(&light);
            u.extend_from_slice(&eye);
            u.extend_from_slice(&[opacity, 0.0, 0.0, 0.0]);
            rs.queue.write_buffer(b, 0, &bytes(&u));
        };
        let see_through = *insert_opacity < 1.0;
        write(&self.flat_uniform, &Matrix4::identity(), 1.0);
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
        self.upload_meshes(rs, scene, inserts.as_deref());
        if let Some(m) = &self.meshes {
            for p in &m.femur {
                write(&p.uniform, &p.placed, 1.0);
            }
            for p in &m.tibia {
                write(&p.uniform, &(tibia_model * p.placed), 1.0);
            }
            for p in &m.insert {
                write(
                    &p.uniform,
                    &(tibia_model * p.placed),
                    insert_opacity.clamp(0.0, 1.0),
                );
            }
        }
        let target = self.target(rs, size);
        let resolved = target.color.create_view(&Default::default());
        // multisampled: drawn into the multisampled targets, resolved into the shown one
        let (cv, dv, resolve) = match (&target.msaa, *antialias) {
            (Some((c, d)), true) => (
                c.create_view(&Default::default()),
                d.create_view(&Default::default()),
                Some(&resolved),
            ),
            _ => (
                target.color.create_view(&Default::default()),
                target.depth.create_view(&Default::default()),
                None,
            ),
        };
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
                    resolve_target: resolve,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color {
                            r: 0.97,
                            g: 0.97,
                            b: 0.97,
                            a: 1.0,
                        }),
                        // a multisampled target is resolved, not kept
                        store: if resolve.is_some() {
                            wgpu::StoreOp::Discard
                        } else {
                            wgpu::StoreOp::Store
                        },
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
            // the target is multisampled only where the adapter can, as are these pipelines
            let pipes = match (&self.msaa_pipelines, resolve) {
                (Some(p), Some(_)) => p,
                _ => &self.pipelines,
            };
            pass.set_pipeline(&pipes.mesh);
            let draw = |pass: &mut wgpu::RenderPass<'_>, parts: &[PartBuffers]| {
                for p in parts.iter().filter(|p| p.counts[lod] > 0) {
                    pass.set_bind_group(0, &p.group, &[]);
                    pass.set_vertex_buffer(0, p.vb[lod].slice(..));
                    pass.draw(0..p.counts[lod], 0..1);
                }
            };
            if femoral {
                draw(&mut pass, &meshes.femur);
            }
            draw(&mut pass, &meshes.tibia);
            // the inserts last of the meshes: see-through, they blend over the rest
            if see_through {
                pass.set_pipeline(&pipes.translucent);
            }
            draw(&mut pass, &meshes.insert);
            if flat_count > 0 {
                pass.set_pipeline(&pipes.flat);
                pass.set_bind_group(0, &self.flat_group, &[]);
                pass.set_vertex_buffer(0, flat_vb.slice(..));
                pass.draw(0..flat_count, 0..1);
            }
        }
        rs.queue.submit([enc.finish()]);
        id
    }
}
