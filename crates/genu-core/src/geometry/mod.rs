//! Geometry: meshes and their I/O, primitive shapes, the parametric TKA implant and bones,
//! and spatial queries.

pub mod bone;
pub mod height_grid;
pub mod implant;
pub mod implant_surface;
pub mod insert_design;
pub mod mesh;
pub mod mesh_report;
mod obj;
pub mod primitives;
pub mod query;
pub mod search;
mod stl;
pub mod surface_nets;
pub mod target;
pub mod trochlea;
pub mod wrap;
