//! What the command-line and app tests share.

/// The shipped model's text with its Hertz contacts on the elastic-foundation law
/// ([`genu_core::model::variants::on_foundation`]).
#[allow(dead_code, reason = "each test file uses a part")]
pub fn foundation_text(shipped: &str) -> String {
    genu_core::model::variants::on_foundation(shipped).expect("a model with Hertz contacts")
}

/// A model whose quasi-static flexion stalls at [`STALL`] (the dynamic solver gets through),
/// written with its meshes into `dir` ([`genu_core::model::variants::write_coarse_hertz`]):
/// the mesh contacts' knee on coarse fan-closed condyles under the sampled Hertz law.
#[allow(dead_code, reason = "each test file uses a part")]
pub fn stall_model(dir: &std::path::Path) -> std::path::PathBuf {
    genu_core::model::variants::write_coarse_hertz(dir).expect("writing the stalling model")
}

/// The configuration (varus, slope, thickness) at which [`stall_model`]'s quasi-static
/// flexion stalls, and the angle (deg): 6° anterior slope, at 108°. With 1° of varus added
/// it converges.
#[allow(dead_code, reason = "each test file uses a part")]
pub const STALL: ([f64; 3], f64) = genu_core::model::variants::COARSE_HERTZ_STALL;
