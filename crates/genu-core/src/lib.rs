//! genu-core: the simulation engine behind genu — model files, geometry, force elements,
//! rigid-body mechanics and the quasi-static and dynamic solvers. It never depends on a GUI.
//!
//! Internally everything is SI (m, rad, N, s, kg); model files are converted once at load
//! time by [`units`].
#![warn(missing_docs)]

pub mod activity;
pub mod budget;
pub mod error;
pub mod geometry;
pub mod math;
pub mod memo;

pub use error::{Error, Result};
pub mod analysis;
pub mod control;
pub mod force;
pub mod mech;
pub mod model;
pub mod parallel;
pub mod planning;
pub mod record;
pub mod scenario;
pub mod solve;
pub mod sync;
pub mod units;
