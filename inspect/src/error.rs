//! The inspection crate's error type: every variant names its cause.

use std::path::PathBuf;

/// Errors of inspection. [`Error::is_bad_input`] maps to exit status 2.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// An error of the scan library (mesh loading, output folders).
    #[error(transparent)]
    Scan(#[from] scan::Error),
    /// The tolerance spec file cannot be parsed or is inconsistent.
    #[error("{path}: tolerance spec: {reason}")]
    Spec { path: PathBuf, reason: String },
    /// The reference (CAD) mesh is unusable: unit, size, topology.
    #[error("reference {path}: {reason}")]
    Reference { path: PathBuf, reason: String },
    /// The scan is unusable: empty, no finite points, no triangles.
    #[error("scan: {0}")]
    BadScan(String),
    /// The scan cannot be aligned to the reference (no overlap, degenerate).
    #[error("alignment: {0}")]
    Alignment(String),
    /// A value given by the caller is out of range.
    #[error("invalid {what}: {reason}")]
    Invalid { what: String, reason: String },
    /// An I/O failure while writing outputs (an environment problem).
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// True for errors caused by the caller's input (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        match self {
            Error::Scan(e) => e.is_bad_input(),
            Error::Io { .. } => false,
            _ => true,
        }
    }

    pub(crate) fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Invalid {
            what: what.into(),
            reason: reason.into(),
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias of the inspection crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
