//! The library's error type: every variant names where the problem is (a
//! file, a field, a contact, a robot) and what is wrong, in one line.

use std::path::PathBuf;

use crate::problem::Problem;

/// Result alias for the library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong reading inputs or solving.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said (shown in the message, not chained).
        error: std::io::Error,
    },
    /// A JSON file is not well formed or does not match the schema.
    #[error("{}: line {line} column {column}: {message}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// What serde said, e.g. "unknown field `tips`".
        message: String,
    },
    /// A value in an input file is well formed but wrong (units, length, range, reference).
    #[error("{}{}: {message}", path.display(), field_part(field))]
    Invalid {
        /// The file.
        path: PathBuf,
        /// The field, as a JSON path such as `contacts[2].joints`.
        field: String,
        /// What is wrong with it.
        message: String,
    },
    /// An episode of the twin failed at a contact (what kind: `failure`).
    #[error("{}: contacts[{contact}]: {message}", path.display())]
    Episode {
        /// The scene file.
        path: PathBuf,
        /// The contact (index into the scene's contacts).
        contact: usize,
        /// What kind of failure, for a caller to match on.
        failure: EpisodeFailure,
        /// What happened, with the values against their limits.
        message: String,
    },
    /// An output file exists and may not be replaced (no `--force`).
    #[error("{}: file exists; not overwriting it (pass --force to replace it)", path.display())]
    OutputExists {
        /// The file.
        path: PathBuf,
    },
    /// What was asked needs a cargo feature this build was made without.
    #[error("{}: {message}", path.display())]
    FeatureDisabled {
        /// The file the request was about.
        path: PathBuf,
        /// The cargo feature, e.g. `rerun`.
        feature: &'static str,
        /// What is refused and how to get it.
        message: String,
    },
    /// The twin cannot build a robot's or the stand's geometry.
    #[error("method 'twin': {message}")]
    UnsupportedGeometry {
        /// What, and why.
        message: String,
    },
    /// A URDF file could not be parsed or uses a feature basecal does not support.
    #[error("{}: {message}", path.display())]
    Urdf {
        /// The URDF file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The contact geometry of a robot does not determine its pose.
    #[error("robot '{robot}': {message}")]
    Degenerate {
        /// The robot whose contacts are degenerate.
        robot: String,
        /// Why.
        message: String,
    },
    /// A solver cannot be applied to these readings.
    #[error("method '{method}': {message}")]
    NotApplicable {
        /// The solver.
        method: String,
        /// Why it cannot run.
        message: String,
    },
    /// Inverse kinematics did not reach the target.
    #[error(
        "inverse kinematics for tip '{tip_link}' did not converge after {iterations} iterations: \
         {position_error_m:.3e} m, {rotation_error_rad:.3e} rad from the target"
    )]
    IkNotConverged {
        /// The tip link.
        tip_link: String,
        /// Iterations used.
        iterations: usize,
        /// Remaining position error.
        position_error_m: f64,
        /// Remaining rotation error (0 for position-only IK).
        rotation_error_rad: f64,
    },
    /// A joint vector has the wrong length for the chain.
    #[error("chain to '{tip_link}' has {expected} joints, got {got} values")]
    JointCount {
        /// The tip link of the chain.
        tip_link: String,
        /// Number of moving joints in the chain.
        expected: usize,
        /// Number of values given.
        got: usize,
    },
}

impl Problem {
    /// The problem placed in `path` at `field` (an empty field is left out).
    pub fn at(self, path: impl Into<PathBuf>, field: impl Into<String>) -> Error {
        Error::invalid(path, field, self.message)
    }
}

/// The kinds of [`Error::Episode`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EpisodeFailure {
    /// A phase, a press again of the convergence check, or the whole
    /// episode ran past its watchdog (a needle that did not settle, a
    /// stand that did not reach its pose).
    Watchdog,
    /// A robot or the stand cannot reach a commanded pose (inverse
    /// kinematics, joint limits, the stand's ranges).
    Unreachable,
    /// An arm link collided with the stand.
    Collision,
    /// The needle missed its cup: it descended past it, or settled without
    /// touching it.
    MissedCup,
}

impl Error {
    /// The error for an output file that exists and may not be replaced.
    pub fn file_exists(path: impl Into<PathBuf>) -> Self {
        Error::OutputExists { path: path.into() }
    }

    /// [`Error::Episode`], its message escaped as [`Error::invalid`]'s.
    pub fn episode(
        path: impl Into<PathBuf>,
        contact: usize,
        failure: EpisodeFailure,
        message: impl Into<String>,
    ) -> Self {
        Error::Episode {
            path: path.into(),
            contact,
            failure,
            message: crate::names::text_escape(&message.into()),
        }
    }

    /// Shorthand for [`Error::Invalid`] (an empty `field` is left out of the message).
    pub fn invalid(path: impl Into<PathBuf>, field: impl Into<String>, message: impl Into<String>) -> Self {
        // Fields and messages quote what the user wrote: escaped, so that
        // an error stays one line and cannot drive a terminal.
        Error::Invalid {
            path: path.into(),
            field: crate::names::text_escape(&field.into()),
            message: crate::names::text_escape(&message.into()),
        }
    }
}

/// `": field"`, or nothing for an empty field.
fn field_part(field: &str) -> String {
    if field.is_empty() {
        String::new()
    } else {
        format!(": {field}")
    }
}

/// A number for a message: positional where that is short, else scientific
/// (`1e-320`, not 320 zeros).
pub fn show_number(value: f64) -> String {
    if value != 0.0 && value.is_finite() && !(1e-4..1e7).contains(&value.abs()) {
        format!("{value:e}")
    } else {
        format!("{value}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_problem_placed_names_the_file_and_the_field_on_one_line() {
        let error = Problem::new("'x\ny' is not a number").at("cell.toml", "stand.rod_length_m");
        assert!(matches!(error, Error::Invalid { .. }));
        assert_eq!(
            error.to_string(),
            "cell.toml: stand.rod_length_m: 'x\\ny' is not a number"
        );
        assert_eq!(
            Problem::new("is empty").at("a.yaml", "").to_string(),
            "a.yaml: is empty"
        );
    }
}
