//! Why a calibration could not be made.

use std::path::PathBuf;

/// What went wrong, with what a user needs to fix it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A file's contents are malformed.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// The line, from 1 (0: the file as a whole).
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The robot description is unusable.
    #[error("robot description: {0}")]
    Robot(String),
    /// The data cannot determine what was asked.
    #[error("not observable: {0}")]
    NotObservable(String),
    /// Too little data.
    #[error("too short: {0}")]
    TooShort(String),
    /// The heading source and the encoders disagree beyond any calibration.
    #[error("heading and encoders disagree: {0}")]
    Disagree(String),
}

/// `Result` with this crate's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
