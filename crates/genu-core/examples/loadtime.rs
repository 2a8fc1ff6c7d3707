//! Development aid: model load times, first and later (shared geometry caches).
use genu_core::model::{Model, Variation};
use std::path::Path;
fn main() {
    let p = Path::new("assets/models/tka_balancing.toml");
    let text = std::fs::read_to_string(p).unwrap();
    let n: usize = std::env::args().nth(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    for v in [0.0, 2.0, 4.0].into_iter().chain(std::iter::repeat_n(-2.0, n - 1)) {
        let t = std::time::Instant::now();
        let _m = Model::from_str_with(&text, "m", Path::new("assets/models"), &Variation { varus_deg: v, ..Default::default() }).unwrap();
        eprintln!("load varus {v}: {:?}", t.elapsed());
    }
}
