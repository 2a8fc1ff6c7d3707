//! Drawing the knee in 3D: the [`camera`], the [`scene`] built from a model configuration
//! (bones, implant, bundles coloured by tension, contact-force arrows and tracks), its levels
//! of detail ([`lod`]), the inserts painted by their gap to the femoral component ([`gap`])
//! and the GPU pipelines ([`gpu`]). The widget that shows it in the app is
//! [`crate::view3d`].
//!
//! The scene is in the femur frame in millimetres (x anterior, y proximal, z medial for the
//! left knee); the tibial group is posed from a result row's Grood–Suntay coordinates.

pub mod camera;
pub mod gap;
pub mod gpu;
pub mod lod;
pub mod scene;

pub use camera::{Camera, ViewPreset};
pub use gpu::{LINES_WGSL, MESH_WGSL};
pub use lod::{cluster, COARSE_CELL_MM, COARSE_MAX_PX_PER_MM};
pub use scene::{tension_colour, Scene};
