//! The results crate's error type: every variant names the database (a
//! PostgreSQL URL with its password masked) and the cause.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The SQLite file cannot be opened, is locked by another writer past the
    /// busy timeout, or a statement failed.
    #[error("results database {path}: {what}: {source}")]
    Sqlite {
        path: PathBuf,
        what: String,
        #[source]
        source: rusqlite::Error,
    },
    /// The PostgreSQL server cannot be reached, refused the login, or a
    /// statement failed.
    #[error("results database {url}: {what}: {source}")]
    Postgres {
        url: String,
        what: String,
        #[source]
        source: postgres::Error,
    },
    /// The database was written by a newer LineMatch (its schema version is
    /// above the ones this build knows).
    #[error("results database {db}: schema version {found} is newer than this build's {known}")]
    NewerSchema { db: String, found: i64, known: i64 },
    /// A value given by the caller is out of range or malformed.
    #[error("invalid {what}: {reason}")]
    Invalid { what: String, reason: String },
    /// An output file could not be written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl Error {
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

/// Result alias of the results crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
