//! genu: the app, the command line and the offscreen renderer, on top of genu-core.
#![warn(missing_docs)]

pub mod app;
pub mod cli;
pub mod insert_sections;
pub mod mailbox;
pub mod metadata;
pub mod output;
pub mod planner;
pub mod planning_figures;
pub mod platform;
pub mod plot;
pub mod pressure_map;
pub mod render;
pub mod report;
pub mod runner;
pub mod settings;
pub mod source;
pub mod squat_figures;
pub mod squats;
pub mod view3d;
