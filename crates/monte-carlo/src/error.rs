//! The typed errors of a sweep: each names the file, the field or the shard it is about.

use std::path::PathBuf;
use thiserror::Error;

/// Why a sweep, a merge or a summary could not be made. A failed *run* is not an error: it is a
/// row with [`super::RunOutcome::Failed`] and its cause, and the sweep goes on.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum MonteCarloError {
    /// A spec, manifest or checkpoint that is not valid RON or JSON.
    #[error("{origin}:{line}:{column}: {message}")]
    Parse {
        /// The file (or the name given for a text).
        origin: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A spec value outside its valid range.
    #[error("{origin}: {field}: {message}")]
    InvalidSpec {
        /// The spec file.
        origin: String,
        /// The field.
        field: String,
        /// What is wrong, with the value.
        message: String,
    },
    /// Invalid command-line or API options (shard, thread count).
    #[error("{0}")]
    InvalidOptions(String),
    /// The base scenario could not be loaded, or a perturbed vehicle is not physical.
    #[error("{0}")]
    Scenario(String),
    /// Reading or writing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A file of a sweep folder is not what the sweep wrote (truncated, edited, a column missing).
    #[error("{}: {message}", path.display())]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An output folder or shard that belongs to another sweep, with what differs.
    #[error("{}: belongs to another sweep ({what})", path.display())]
    ForeignSweep {
        /// The folder.
        path: PathBuf,
        /// What differs.
        what: String,
    },
    /// Another process is writing to the output folder.
    #[error("{}: another sweep or merge is writing to this folder (it holds {}/.lock); wait for it or use another output folder", path.display(), path.display())]
    Locked {
        /// The folder.
        path: PathBuf,
    },
    /// The shards given to a merge are not one complete set.
    #[error("merge: {0}")]
    Shards(String),
    /// A value could not be encoded (RON or JSON) for writing.
    #[error("cannot encode {what}: {message}")]
    Encode {
        /// What.
        what: &'static str,
        /// The encoder's message.
        message: String,
    },
    /// A figure could not be drawn.
    #[error("figure {}: {message}", path.display())]
    Figure {
        /// The figure's file.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
}

/// Writes a file atomically ([`figures::write_atomic_io`]), the error naming it.
pub(crate) fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<(), MonteCarloError> {
    figures::write_atomic_io(path, bytes).map_err(MonteCarloError::io(path))
}

/// Reads a file to a string, the error naming it.
pub(crate) fn read_file(path: &std::path::Path) -> Result<String, MonteCarloError> {
    std::fs::read_to_string(path).map_err(MonteCarloError::io(path))
}

/// Parses a JSON file of a sweep folder, the error naming it with line and column.
pub(crate) fn read_json<T: serde::de::DeserializeOwned>(
    path: &std::path::Path,
) -> Result<T, MonteCarloError> {
    serde_json::from_str(&read_file(path)?).map_err(|e| MonteCarloError::Parse {
        origin: path.display().to_string(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })
}

/// JSON of a value written into a sweep folder (indented when `pretty`).
pub(crate) fn to_json<T: serde::Serialize>(
    what: &'static str,
    value: &T,
    pretty: bool,
) -> Result<String, MonteCarloError> {
    let text = if pretty {
        serde_json::to_string_pretty(value)
    } else {
        serde_json::to_string(value)
    };
    text.map_err(|e| MonteCarloError::Encode {
        what,
        message: e.to_string(),
    })
}

impl MonteCarloError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io { path, source }
    }
}
