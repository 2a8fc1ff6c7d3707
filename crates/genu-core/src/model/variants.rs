//! A model text's contacts moved to another geometry or law, text to text (the spans of the
//! result point into the result): the shipped model on the sampled geometry or on the elastic
//! foundation, for comparisons, tests and benchmarks.

/// The text with its contacts' `geometry = "analytic"` (the built-in implant in closed form)
/// set to `geometry` (`"sampled"`: the insert's grid against the component's mesh); `None`
/// if no contact has the analytic geometry.
pub fn with_geometry(text: &str, geometry: &str) -> Option<String> {
    let analytic = "geometry = \"analytic\"";
    text.contains(analytic)
        .then(|| text.replace(analytic, &format!("geometry = \"{geometry}\"")))
}

/// The text with its Hertz contacts on the elastic-foundation law (E 648 MPa, ν 0.46,
/// h 10 mm: thesis Table 9; the sampled body's upward faces as elements against the target's
/// mesh): their `geometry`, `stiffness_n_per_mm_e` and `exponent` lines dropped. `None` if
/// no contact has the Hertz law.
pub fn on_foundation(text: &str) -> Option<String> {
    let hertz = "law = \"hertz\"";
    text.contains(hertz).then(|| {
        text.replace(
            hertz,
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
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The shipped model on either variant loads; a text without such contacts gives `None`.
    #[test]
    fn the_shipped_model_loads_on_each_variant() {
        let shipped = include_str!("../../../../assets/models/tka_balancing.toml");
        let base = std::path::Path::new(".");
        for text in [
            with_geometry(shipped, "sampled").unwrap(),
            on_foundation(shipped).unwrap(),
        ] {
            crate::model::Model::from_str(&text, "tka.toml", base).unwrap();
        }
        assert!(on_foundation("[model]\n").is_none() && with_geometry("", "x").is_none());
    }
}
