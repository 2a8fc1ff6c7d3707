//! What the command-line and app tests share.

/// The shipped model's text with its Hertz contacts on the elastic-foundation law (E 648 MPa,
/// ν 0.46, h 10 mm; the insert's upward faces as elements against the component's mesh).
/// Its quasi-static solver stalls where the shipped analytic contact converges: [`STALL`].
pub fn foundation_text(shipped: &str) -> String {
    assert!(shipped.contains("law = \"hertz\""), "test setup");
    shipped
        .replace(
            "law = \"hertz\"",
            "law = \"foundation\"\nmodulus_mpa = 648\npoisson = 0.46\nlayer_thickness_mm = 10",
        )
        .lines()
        .filter(|l| {
            !l.starts_with("geometry = \"analytic\"")
                && !l.starts_with("stiffness_n_per_mm_e =")
                && !l.starts_with("exponent =")
        })
        .map(|l| format!("{l}\n"))
        .collect()
}

/// A configuration (varus, slope, thickness) whose quasi-static flexion on
/// [`foundation_text`] stalls, and the angle (deg): 2° valgus, 3° anterior slope, +3 mm at
/// 29°. The dynamic solver gets through.
#[allow(dead_code, reason = "each test file uses a part")]
pub const STALL: ([f64; 3], f64) = ([-2.0, -3.0, 3.0], 29.0);
