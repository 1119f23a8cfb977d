//! A value's problem before it is placed in a file: [`Problem`] and the
//! `problem!` macro. A leaf module, so that every module may use it (the
//! error type, which places a problem, depends on `names`, and `names`
//! reports its problems with this).

/// What is wrong with a value on its own, before the caller knows where it
/// came from: a flag's argument, a name, a bag message, a YAML document, a
/// URDF tree handed over in memory. `Problem::at` places it in a file and
/// a field (`Error::Invalid`); a command-line parser shows it after the
/// flag. Its message is one line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{message}")]
pub struct Problem {
    /// What is wrong, e.g. "expected KEY=VALUE".
    pub message: String,
}

impl Problem {
    /// A problem with this message.
    pub fn new(message: impl Into<String>) -> Self {
        Problem {
            message: message.into(),
        }
    }
}

impl From<String> for Problem {
    fn from(message: String) -> Self {
        Problem { message }
    }
}

impl From<Problem> for String {
    fn from(problem: Problem) -> Self {
        problem.message
    }
}

impl From<&str> for Problem {
    fn from(message: &str) -> Self {
        Problem::new(message)
    }
}

/// A [`Problem`] from a `format!` text.
macro_rules! problem {
    ($($arg:tt)*) => {
        $crate::problem::Problem::new(format!($($arg)*))
    };
}
pub(crate) use problem;
