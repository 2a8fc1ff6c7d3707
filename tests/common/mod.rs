//! What the command-line and app tests share.

/// The shipped model's text with its Hertz contacts on the elastic-foundation law
/// ([`genu_core::model::variants::on_foundation`]). Its quasi-static solver stalls where the
/// shipped analytic contact converges: [`STALL`].
pub fn foundation_text(shipped: &str) -> String {
    genu_core::model::variants::on_foundation(shipped).expect("a model with Hertz contacts")
}

/// A configuration (varus, slope, thickness) whose quasi-static flexion on
/// [`foundation_text`] stalls, and the angle (deg): 2° valgus, 3° anterior slope, +3 mm at
/// 29°. The dynamic solver gets through.
#[allow(dead_code, reason = "each test file uses a part")]
pub const STALL: ([f64; 3], f64) = ([-2.0, -3.0, 3.0], 29.0);
