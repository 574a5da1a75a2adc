//! The library's one error type.
//!
//! Every message names what was wrong (the file, the key or flag, the value), what is allowed,
//! and how to fix it. The binary prints it as `error: ...` and exits with code 2.

use std::path::PathBuf;

/// Everything that can go wrong in trainsweep's library code.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A design variable outside its allowed range.
    #[error(
        "{name} = {value} is outside its allowed range {lo} ..= {hi} {unit}; \
         pass a value inside the range{hint}"
    )]
    OutOfBounds {
        name: &'static str,
        value: f64,
        lo: f64,
        hi: f64,
        unit: &'static str,
        hint: &'static str,
    },

    /// A value that is not a usable number (NaN, infinite, zero or negative, not numeric).
    #[error("{what} = {value}: {reason}")]
    InvalidValue {
        what: String,
        value: String,
        reason: String,
    },

    /// A name that is not one of a fixed set (material, placement, sampler, ...).
    #[error("{what} = {value:?} is not known; use one of: {allowed}")]
    UnknownName {
        what: &'static str,
        value: String,
        allowed: String,
    },

    /// A TOML file that does not parse or does not match its schema.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Toml {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },

    /// A file-level problem found after parsing (a key with a bad value).
    #[error("{}: {message}", path.display())]
    File { path: PathBuf, message: String },

    /// An I/O failure, with the path it happened on. The cause is part of the message (and not
    /// a `source()`), so `{:#}` chains print it once.
    #[error("{}: {cause}", path.display())]
    Io {
        path: PathBuf,
        cause: std::io::Error,
    },

    /// Anything else that is the caller's input at fault.
    #[error("{0}")]
    Input(String),

    /// A stop request (a signal) ended the run cleanly: every finished chunk file is on disk
    /// and complete, the unfinished one was removed.
    #[error(
        "stopped by {}: {done} of {total} chunk files of this run are complete on disk; the \
         chunk being written was abandoned whole and no unfinished file looks finished",
        signal_name(*signal)
    )]
    Interrupted { signal: i32, done: u64, total: u64 },
}

/// `SIGINT`, `SIGTERM`, or `signal N`.
pub fn signal_name(signal: i32) -> String {
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        1 => "SIGHUP".into(),
        n => format!("signal {n}"),
    }
}

/// Shorthand for results in this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// Wraps an I/O error with the path it happened on.
    pub fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            cause,
        }
    }

    /// Turns a `toml` deserialisation error into one that names the file, line and column.
    pub fn toml(path: impl Into<PathBuf>, text: &str, err: &toml::de::Error) -> Self {
        let (line, column) = match err.span() {
            Some(span) => line_col(text, span.start),
            None => (1, 1),
        };
        Error::Toml {
            path: path.into(),
            line,
            column,
            message: err.message().trim().to_string(),
        }
    }
}

/// 1-based line and column of a byte offset in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let column = before.rfind('\n').map_or(offset, |nl| offset - nl - 1) + 1;
    (line, column)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_from_one() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }
}
