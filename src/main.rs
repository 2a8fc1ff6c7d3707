//! genu: multibody simulator of prosthetic and anatomical knees.
#![warn(missing_docs)]

mod cli;
mod output;
mod plot;

fn main() -> std::process::ExitCode {
    match cli::run() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("genu: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
