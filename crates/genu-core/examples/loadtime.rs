//! Development aid: model load times, first and later (shared geometry caches).
//! `loadtime [N] [MODEL.toml]`: N builds of the shipped model (or of MODEL, e.g. one whose
//! meshes are files).
use genu_core::model::{Model, Variation};
use std::path::Path;
fn main() {
    let model = std::env::args()
        .nth(2)
        .unwrap_or_else(|| "assets/models/tka_balancing.toml".into());
    let p = Path::new(&model);
    let text = std::fs::read_to_string(p).unwrap();
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    for v in [0.0, 2.0, 4.0]
        .into_iter()
        .chain(std::iter::repeat_n(-2.0, n - 1))
    {
        let t = std::time::Instant::now();
        let _m = Model::from_str_with(
            &text,
            "m",
            p.parent().unwrap_or(Path::new(".")),
            &Variation {
                varus_deg: v,
                ..Default::default()
            },
        )
        .unwrap();
        eprintln!("load varus {v}: {:?}", t.elapsed());
    }
}
