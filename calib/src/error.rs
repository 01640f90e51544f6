//! Errors of the calibration crate; each names its cause (file, field, view).

use std::path::PathBuf;

/// Result with the calibration [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// What can go wrong while capturing or solving a calibration.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {cause}")]
    Io {
        path: PathBuf,
        // Not `source`: the message already carries it (anyhow would print it twice).
        cause: std::io::Error,
    },
    /// A file was read but its content is invalid.
    #[error("{path}: {reason}")]
    Parse { path: PathBuf, reason: String },
    /// A value is out of its valid range.
    #[error("invalid {what}: {reason}")]
    Invalid { what: String, reason: String },
    /// The solve could not proceed (too few usable views, a degenerate view set, …).
    #[error("calibration failed: {0}")]
    Solve(String),
    /// An error of the scan library (rig files, simulator parameters).
    #[error(transparent)]
    Scan(#[from] scan::Error),
    /// An image could not be encoded or decoded.
    #[error("{path}: {reason}")]
    Image { path: PathBuf, reason: String },
}

impl Error {
    /// Whether the input was at fault (a file's content, a value, views that
    /// cannot be solved; the CLI's exit 2) rather than the environment (I/O).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Io { .. } => false,
            Error::Scan(e) => e.is_bad_input(),
            _ => true,
        }
    }

    /// An [`Error::Invalid`] naming the value and why it is wrong.
    pub fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Error {
        Error::Invalid {
            what: what.into(),
            reason: reason.into(),
        }
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Error {
        Error::Io {
            path: path.into(),
            cause: source,
        }
    }
}
