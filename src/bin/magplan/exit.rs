//! How a command fails: bad input (exit 2) or an internal failure (exit 1).

use std::process::ExitCode;

/// A failed command, classified for its exit status.
#[derive(Debug)]
pub enum Failure {
    /// The user's input is wrong; the message names it, says what is wrong and the fix.
    BadInput(anyhow::Error),
    /// Something went wrong inside magplan or the machine (an I/O failure, a bug).
    Internal(anyhow::Error),
}

impl Failure {
    /// Prints the error chain to stderr and returns the exit status.
    pub fn report(self) -> ExitCode {
        let (code, err) = match self {
            Failure::BadInput(e) => (2, e),
            Failure::Internal(e) => (1, e),
        };
        eprintln!("error: {err}");
        for cause in err.chain().skip(1) {
            eprintln!("  caused by: {cause}");
        }
        ExitCode::from(code)
    }
}

/// Marks an error as bad input (exit 2).
pub fn bad_input<E: Into<anyhow::Error>>(e: E) -> Failure {
    Failure::BadInput(e.into())
}

/// Marks an error as an internal failure (exit 1).
pub fn internal<E: Into<anyhow::Error>>(e: E) -> Failure {
    Failure::Internal(e.into())
}
