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
    /// A run reached a state its model does not hold in (a foundation element through its
    /// layer, the muscles asked more than they have): where, and what.
    #[error("{scenario}: stopped at {at}: {what}")]
    OutOfRange {
        /// Scenario name.
        scenario: String,
        /// Where: e.g. `t = 1.234 s`.
        at: String,
        /// What, with the numbers.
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

impl Error {
    /// Whether the error is a solver's failure on a valid model — it did not converge, or its
    /// state became non-finite — where the other solver may get through (the app, `--solver
    /// auto` and the command line's hint all decide by this). Not for an invalid model, file
    /// or parameter, which no solver can run, nor for a cancelled run.
    pub fn is_solver_failure(&self) -> bool {
        matches!(self, Error::Convergence { .. } | Error::NonFinite { .. })
    }
}

/// Result with genu-core's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    /// Only a failed solve calls for the other solver; a bad model, file or parameter, or a
    /// cancelled run, does not.
    #[test]
    fn only_failed_solves_are_solver_failures() {
        let at = || ("passive_flexion".to_string(), "driver 37.0°".to_string());
        let (scenario, a) = at();
        assert!(Error::Convergence {
            scenario,
            at: a,
            residual: 0.2,
            iterations: 40,
            detail: String::new()
        }
        .is_solver_failure());
        let (scenario, a) = at();
        assert!(Error::NonFinite {
            scenario,
            at: a,
            body: "body 'tibia'".into(),
            what: "pose".into()
        }
        .is_solver_failure());
        let (scenario, a) = at();
        assert!(!Error::Cancelled { scenario, at: a }.is_solver_failure());
        assert!(!Error::InvalidParameter {
            name: "varus_deg".into(),
            message: "within ±6°".into()
        }
        .is_solver_failure());
        assert!(!Error::Model {
            file: "m.toml".into(),
            line: 3,
            col: 1,
            field: "bodies".into(),
            message: "missing".into()
        }
        .is_solver_failure());
        assert!(!Error::Mesh {
            file: "a.obj".into(),
            message: "open".into()
        }
        .is_solver_failure());
        assert!(!Error::Io {
            path: "a.obj".into(),
            source: std::io::Error::other("gone")
        }
        .is_solver_failure());
    }
}
