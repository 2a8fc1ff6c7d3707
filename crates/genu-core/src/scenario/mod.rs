//! Scenarios: what a model is made to do, producing a [`crate::record::Record`].

pub mod calibration;
pub mod doe;
pub mod gaps;
pub mod passive_flexion;
pub mod pid_tuning;
pub mod squat;
pub mod stress;
pub mod variations;
