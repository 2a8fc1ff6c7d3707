//! The built-in squat on both insert designs (medial-pivot, ultra-congruent), each on its own
//! thread: what `genu compare-squat` writes and the app's squat tab shows. Each run is the same
//! bit for bit alone or beside the other.

use crate::source::Source;
use genu_core::scenario::squat::{run, Squat, SquatOptions};

/// When the built-in squats' descent starts (s; their setpoint's start): before it the leg
/// settles from its assembly pose, which the figures leave out.
pub const DESCENT_START_S: f64 = 0.2;

/// The designs, in the order of the results: (key, label).
pub const DESIGNS: [(&str, &str); 2] = [("mp", "MP"), ("uc", "UC")];

/// Both built-in squats, in [`DESIGNS`]' order, each its result or why it failed.
pub fn run_builtin() -> Vec<Result<Squat, String>> {
    genu_core::parallel::map_indexed(
        DESIGNS.len(),
        DESIGNS.len(),
        |i| {
            let d = DESIGNS[i].0;
            let src = Source::builtin_squat(d).ok_or_else(|| format!("no built-in squat '{d}'"))?;
            let model = src.model(&Default::default()).map_err(|e| e.to_string())?;
            let opts = SquatOptions::from_model(&model).map_err(|e| e.to_string())?;
            run(&model, &opts).map_err(|e| e.to_string())
        },
        |_| {},
    )
}
