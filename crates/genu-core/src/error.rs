//! genu-core's error type. Every message says where (file:line:col and field, or scenario and
//! angle/time) and what was expected, so a user can fix the input without reading code.

use std::path::PathBuf;

/// Errors of model loading, geometry and the solvers.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A model file field is wrong: `file:line:col: field: message`.
    #[error("{file}:{line}:{col}: {field}: {message}")]
    Model {
        /// Model file (or `<built-in>` name).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// Dotted field path, e.g. `bodies.tibia.mass_kg`.
        field: String,
        /// What was found and what was expected.
        message: String,
    },
    /// A mesh file is unreadable, malformed, degenerate or open.
    #[error("{file}: {message}")]
    Mesh {
        /// Mesh file path.
        file: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// File input/output failed.
    #[error("{path}: {source}")]
    Io {
        /// The path that failed.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A solver did not converge.
    #[error("{scenario}: did not converge at {at}: residual {residual:.3e} after {iterations} iterations ({detail})")]
    Convergence {
        /// Scenario name.
        scenario: String,
        /// Where: e.g. `driver 37.0°` or `t = 1.234 s`.
        at: String,
        /// Norm of the residual (N and N·m, scaled as documented by the solver).
        residual: f64,
        /// Iterations done.
        iterations: usize,
        /// Extra detail (which coordinate, line search state …).
        detail: String,
    },
    /// A state became non-finite (NaN or infinite).
    #[error("{scenario}: non-finite state at {at}: {body} ({what})")]
    NonFinite {
        /// Scenario name.
        scenario: String,
        /// Where: time or angle.
        at: String,
        /// What is not finite: `body 'tibia'` or `element 'aMCL'`.
        body: String,
        /// Which quantity.
        what: String,
    },
    /// A run was cancelled by its caller (a newer request replaced it).
    #[error("{scenario}: cancelled at {at}")]
    Cancelled {
        /// Scenario name.
        scenario: String,
        /// Where it stopped.
        at: String,
    },
    /// A parameter given through the API is out of its valid range.
    #[error("invalid parameter {name}: {message}")]
    InvalidParameter {
        /// Parameter name with unit.
        name: String,
        /// What was expected.
        message: String,
    },
}

/// Result with genu-core's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
