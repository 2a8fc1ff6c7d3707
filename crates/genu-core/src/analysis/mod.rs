//! Measures computed from states and results: joint kinematics, and the signal processing of
//! result curves (zero-phase low-pass filtering, power spectral density).

pub mod butterworth;
pub mod jcs;
pub mod welch;
