//! How a command ends: its exit status and the message that says why.
//!
//! | status | meaning |
//! |---|---|
//! | 0 | success: the job ran and its checks passed |
//! | 1 | the job ran (its outputs are written) but failed or its checks failed: a simulation or link error, a soak invariant broken, an identification that produced no usable `C_R` (unless `[identify] required = false`) |
//! | 2 | bad usage or bad input, found before anything ran: a flag, a scenario key, an `--out` that exists or cannot be written, a job over its limits |
//!
//! `docs/outputs.md` documents the same table; the CLI tests run the binary
//! for each status.

use std::fmt;
use std::process::ExitCode;

use crosstrack_sim::runner::RunError;

/// Why a command did not succeed.
#[derive(Debug)]
pub(crate) enum Error {
    /// Status 2: bad usage or bad input.
    Input(String),
    /// Status 1: the job failed, or its checks did.
    Failed(String),
}

impl Error {
    /// Status 2, with `message`.
    pub(crate) fn input(message: impl fmt::Display) -> Self {
        Self::Input(message.to_string())
    }

    /// Status 1, with `message`.
    pub(crate) fn failed(message: impl fmt::Display) -> Self {
        Self::Failed(message.to_string())
    }

    /// The process's exit status.
    pub(crate) fn code(&self) -> ExitCode {
        match self {
            Self::Failed(_) => ExitCode::from(1),
            Self::Input(_) => ExitCode::from(2),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Input(m) | Self::Failed(m) => f.write_str(m),
        }
    }
}

/// A scenario the runner refused is bad input; a simulation or a link that
/// failed is a failed job.
impl From<RunError> for Error {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Scenario(_) => Self::input(e),
            RunError::Executive(_) | RunError::Link(_) | RunError::DriveFit(_) => Self::failed(e),
        }
    }
}
