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
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

fn bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_ne_bytes()).collect()
}

fn mat_bytes(m: &Matrix4<f32>) -> Vec<f32> {
    m.as_slice().to_vec() // column-major, as WGSL expects
}

/// The GPU side: pipelines, buffers and the target textures.
pub(crate) struct Gpu {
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
    pub(crate) fn new(rs: &egui_wgpu::RenderState) -> Gpu {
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
    pub(crate) fn upload_meshes(
        &mut self,
        rs: &egui_wgpu::RenderState,
        scene: &std::sync::Arc<Scene>,
    ) {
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
        } = view;
        let (size, lod, femoral) = (*size, *lod, *femoral);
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
            if femoral {
                pass.set_bind_group(0, &self.femur_group, &[]);
                pass.set_vertex_buffer(0, meshes.femur_vb[lod].slice(..));
                pass.draw(0..meshes.femur_counts[lod], 0..1);
            }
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
