//! The one error type of the core library.
//!
//! Every variant names its cause: the file, the field, the value. Binaries map
//! [`Error::is_bad_input`] to exit status 2.

use std::path::PathBuf;

/// Errors of the scan library.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A configuration file (rig YAML, parameters) is malformed or invalid.
    #[error("{path}: field `{field}`: {reason}")]
    Config {
        path: PathBuf,
        field: String,
        reason: String,
    },
    /// A configuration file could not be parsed at all.
    #[error("{path}: cannot parse: {reason}")]
    Parse { path: PathBuf, reason: String },
    /// A mesh file is unreadable, malformed or empty.
    #[error("{path}: bad mesh: {reason}")]
    Mesh { path: PathBuf, reason: String },
    /// A value given by the caller is out of range or inconsistent.
    #[error("invalid {what}: {reason}")]
    Invalid { what: String, reason: String },
    /// An image file is unreadable or its size/encoding is wrong.
    #[error("{path}: bad image: {reason}")]
    Image { path: PathBuf, reason: String },
    /// A refinement model file is missing, not ONNX, or breaks the contract.
    #[error("{path}: bad model: {reason}")]
    Model { path: PathBuf, reason: String },
    /// The ONNX Runtime library is missing, too old or failed (an environment
    /// problem, not bad input).
    #[error("ONNX Runtime: {reason}")]
    Runtime { reason: String },
    /// An I/O failure on a named path.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// True for errors caused by the caller's input (exit status 2), false for
    /// environment failures such as a full disk.
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, Error::Io { .. } | Error::Runtime { .. })
    }

    pub(crate) fn invalid(what: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Invalid {
            what: what.into(),
            reason: reason.into(),
        }
    }

    /// A failure while writing an output file: an environment problem (disk full,
    /// permissions), not bad input.
    pub(crate) fn write_failed(path: &std::path::Path, e: impl std::fmt::Display) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(e.to_string()),
        }
    }

    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Result alias of the scan library.
pub type Result<T, E = Error> = std::result::Result<T, E>;
