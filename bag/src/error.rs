//! Errors of bag files.

use std::path::PathBuf;

/// What went wrong with a bag, naming the file and the cause.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: {reason}")]
    Io { path: PathBuf, reason: String },
    #[error("{path}: not an MCAP file ({reason})")]
    NotMcap { path: PathBuf, reason: String },
    #[error("{path}: {reason}")]
    Format { path: PathBuf, reason: String },
    #[error("{path}: the bag holds no messages")]
    Empty { path: PathBuf },
    #[error("unknown message type `{0}` (not among linematch-msgs' types)")]
    UnknownType(String),
    #[error("topic `{topic}`: {reason}")]
    Topic { topic: String, reason: String },
    #[error("{path}: writing failed: {reason} (chunks written before are kept: `linematch bag recover` rewrites them into a valid bag)")]
    Write { path: PathBuf, reason: String },
    #[error("{0}")]
    Invalid(String),
}

impl BagError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> BagError {
        BagError::Io {
            path: path.into(),
            reason: source.to_string(),
        }
    }
}
