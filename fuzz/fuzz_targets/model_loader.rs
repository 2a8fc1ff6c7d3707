//! The model loader on arbitrary text: a model or a `file:line:col` error, never a panic; a
//! model it returns evaluates to finite loads and outputs at its assembly pose.
//!
//! Paths under /dev, /proc and /sys are skipped: an endless device is read to the mesh budget
//! (512 MiB) and refused, correct but too slow for a fuzzer's every input.
#![no_main]

use genu_core::mech::{EvalOptions, Loads, Workspace};
use genu_core::model::Model;
use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if ["/dev", "/proc", "/sys"].iter().any(|d| text.contains(d)) {
        return;
    }
    match Model::from_str(text, "fuzz.toml", Path::new("/nonexistent-genu-fuzz")) {
        Err(e) => {
            let e = e.to_string();
            assert!(!e.is_empty());
        }
        Ok(m) => {
            let sys = &m.system;
            let mut ws = Workspace::new(sys);
            let mut loads = Loads::new(sys.ndof, true);
            let mut out = vec![0.0; *sys.output_offsets.last().unwrap_or(&0)];
            sys.evaluate(&mut ws, &m.assembly, EvalOptions::DYNAMIC, &mut loads, &mut out);
            assert!(loads.q.iter().all(|x| x.is_finite()), "non-finite load");
            assert!(loads.k.iter().chain(loads.d.iter()).all(|x| x.is_finite()), "non-finite Jacobian");
            assert!(out.iter().all(|x| x.is_finite()), "non-finite output");
        }
    }
});
