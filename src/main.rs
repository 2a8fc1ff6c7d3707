//! genu: multibody simulator of prosthetic and anatomical knees.
#![warn(missing_docs)]

use std::process::ExitCode;
use std::sync::{Arc, Mutex};

/// The exit code of a run that ended in a panic (a bug): `EX_SOFTWARE`.
const INTERNAL_ERROR: u8 = 70;

fn main() -> ExitCode {
    // a panic anywhere (a sweep's workers too) is reported once, below, not as Rust's
    // "thread panicked" lines
    let seen: Arc<Mutex<Option<String>>> = Arc::default();
    let record = seen.clone();
    std::panic::set_hook(Box::new(move |info| {
        let what = genu::platform::panic_message(info);
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        // what the panicking thread was running (a sweep's worker: its configuration)
        let doing = genu_core::activity::current()
            .map(|d| format!("\n  in: {d}"))
            .unwrap_or_default();
        let mut slot = genu_core::sync::lock(&record);
        slot.get_or_insert(format!("{what}{at}{doing}"));
    }));
    match std::panic::catch_unwind(genu::cli::run) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("genu: error: {e:#}");
            ExitCode::FAILURE
        }
        Err(_) => {
            let what = genu_core::sync::lock(&seen).take().unwrap_or_default();
            let args: Vec<String> = std::env::args().collect();
            eprintln!("{}", genu::cli::internal_error_report(&args, &what));
            ExitCode::from(INTERNAL_ERROR)
        }
    }
}
