//! Measures computed from states: joint kinematics.

pub mod jcs;
