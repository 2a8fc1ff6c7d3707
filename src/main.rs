//! genu: multibody simulator of prosthetic and anatomical knees.
#![warn(missing_docs)]

fn main() -> std::process::ExitCode {
    match genu::cli::run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("genu: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
