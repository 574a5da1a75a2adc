//! The library's one error type.
//!
//! Every message names what was wrong (the file, the key or flag, the value), what is allowed,
//! and how to fix it. The binary prints it as `error: ...` and exits with
//! [`Error::exit_code`]: 2 for bad input or an I/O error, [`EXIT_INTERNAL`] for a bug
//! ([`Error::Internal`]), 128 + the signal for a stop.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | the job ran, but its answer is "no": no feasible design, an incomplete dataset, a failed check |
//! | 2 | bad input or an I/O error: the message names the file, the field, the value and the fix |
//! | 70 | an internal error, a bug in trainsweep: the message says what to report |
//! | 130, 143 | stopped by SIGINT (Ctrl-C) or SIGTERM: every finished result is on disk; run again to resume |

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
        /// The variable's name, as in the spec and the Parquet columns (`p0_gauge_pa`).
        name: &'static str,
        /// The value given, in the variable's unit.
        value: f64,
        /// The smallest allowed value, in the variable's unit.
        lo: f64,
        /// The largest allowed value, in the variable's unit.
        hi: f64,
        /// The unit of `value`, `lo` and `hi` (`m`, `Pa`).
        unit: &'static str,
        /// Text appended to the fix (`, or --allow-out-of-bounds to ...`); empty for none.
        hint: &'static str,
    },

    /// A value that is not a usable number (NaN, infinite, zero or negative, not numeric).
    #[error("{what} = {value}: {reason}")]
    InvalidValue {
        /// What the value is for: the key, flag or quantity.
        what: String,
        /// The value as given, printed.
        value: String,
        /// Why it cannot be used, and what would be accepted.
        reason: String,
    },

    /// A name that is not one of a fixed set (material, placement, sampler, ...).
    #[error("{what} = {value:?} is not known; use one of: {allowed}")]
    UnknownName {
        /// The kind of name asked for (`material`, `placement`, `sampler`).
        what: &'static str,
        /// The name given.
        value: String,
        /// The known names, comma-separated.
        allowed: String,
    },

    /// A TOML file that does not parse or does not match its schema.
    #[error("{}:{line}:{column}: {message}", path.display())]
    Toml {
        /// The file that failed to parse.
        path: PathBuf,
        /// 1-based line of the problem.
        line: usize,
        /// 1-based column of the problem.
        column: usize,
        /// The parser's or the schema's description of the problem.
        message: String,
    },

    /// A file-level problem found after parsing (a key with a bad value).
    #[error("{}: {message}", path.display())]
    File {
        /// The file with the problem.
        path: PathBuf,
        /// What is wrong (the key, the value) and how to fix it.
        message: String,
    },

    /// An I/O failure, with the path it happened on. The cause is part of the message (and not
    /// a `source()`), so `{:#}` chains print it once.
    #[error("{}: {cause}", path.display())]
    Io {
        /// The file or directory the operation was on.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },

    /// Anything else that is the caller's input at fault.
    #[error("{0}")]
    Input(String),

    /// A failure that is not the input's fault: a bug in trainsweep (a thread that panicked,
    /// an optimiser that failed on finite numbers). The message asks for a report.
    #[error(
        "internal error (a bug in trainsweep {version}): {0}; please report it with the \
         command you ran and this message",
        version = env!("CARGO_PKG_VERSION")
    )]
    Internal(String),

    /// Another error, with what was being done when it happened in front
    /// (`searching pvc, piston behind: ...`). The cause is part of the message, not a
    /// `source()`, so `{:#}` chains print it once; its exit code is the cause's.
    #[error("{what}: {inner}")]
    Context {
        /// What was being done (`searching pvc, piston behind`).
        what: String,
        /// The error that happened while doing it.
        inner: Box<Error>,
    },

    /// A stop request (a signal, or an [`Observer`](crate::observe::Observer) that answered
    /// stop) ended the stage cleanly. A sweep's finished chunk files are on disk and complete
    /// (`done` of `total`), the unfinished one was removed; a stage without chunk files
    /// (`total` 0) wrote nothing.
    #[error("{}", interrupted_text(*signal, *done, *total))]
    Interrupted {
        /// The signal number (2 for SIGINT, 15 for SIGTERM); it sets the exit code 128 + signal.
        signal: i32,
        /// Chunk files of this run complete on disk (`pipeline::evaluate_rows_of` counts the
        /// designs evaluated instead, with nothing on disk).
        done: u64,
        /// Chunk files this run has in all (designs, for `evaluate_rows_of`); 0 for a stage
        /// without chunk files.
        total: u64,
    },
}

/// The message of [`Error::Interrupted`].
fn interrupted_text(signal: i32, done: u64, total: u64) -> String {
    let by = signal_name(signal);
    if total == 0 {
        return format!("stopped by {by} before the stage finished; it wrote nothing");
    }
    format!(
        "stopped by {by}: {done} of {total} chunk files of this run are complete on disk; the \
         chunk being written was abandoned whole and no unfinished file looks finished"
    )
}

/// `SIGINT`, `SIGTERM`, or `signal N`.
pub(crate) fn signal_name(signal: i32) -> String {
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        1 => "SIGHUP".into(),
        n => format!("signal {n}"),
    }
}

/// The exit code of an internal error (a bug): `EX_SOFTWARE` of BSD's sysexits.
pub const EXIT_INTERNAL: u8 = 70;

/// Shorthand for results in this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// The process exit code for this error: [`EXIT_INTERNAL`] for a bug, 128 + the signal
    /// for a stop, 2 for everything else (bad input, I/O).
    ///
    /// ```
    /// use trainsweep::Error;
    /// assert_eq!(Error::Input("x".into()).exit_code(), 2);
    /// assert_eq!(Error::Internal("x".into()).exit_code(), 70);
    /// assert_eq!(Error::Interrupted { signal: 2, done: 0, total: 1 }.exit_code(), 130);
    /// ```
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Context { inner, .. } => inner.exit_code(),
            Error::Internal(_) => EXIT_INTERNAL,
            Error::Interrupted { signal, .. } => (128 + signal.clamp(&0, &127)) as u8,
            _ => 2,
        }
    }

    /// This error with `what` was being done in front (see [`Error::Context`]).
    ///
    /// ```
    /// use trainsweep::Error;
    /// let e = Error::Internal("x".into()).context("searching pvc");
    /// assert!(e.to_string().starts_with("searching pvc: internal error"));
    /// assert_eq!(e.exit_code(), 70);
    /// ```
    pub fn context(self, what: impl Into<String>) -> Self {
        Error::Context {
            what: what.into(),
            inner: Box::new(self),
        }
    }

    /// Wraps an I/O error with the path it happened on.
    pub fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            cause,
        }
    }

    /// A TOML error of `text` with the offending line quoted, so the message names the key
    /// and the value even when the parser's own text does not (`invalid type: string "abc",
    /// expected f64`). Other errors, and a missing key (no line of its own), are returned as
    /// they are.
    pub fn quoting_line(self, text: &str) -> Self {
        if let Error::Toml { line, message, .. } = &self {
            if message.starts_with("missing field") {
                return self;
            }
            if let Some(src) = text.lines().nth(line.saturating_sub(1)) {
                let src = src.trim();
                // Not when the message already says it (a value of the wrong type names its key).
                if !src.is_empty() && !message.contains(src) {
                    return Error::Input(format!("{self} (in `{src}`)"));
                }
            }
        }
        self
    }

    /// A file the user named with `flag` could not be read: the message says which flag to fix
    /// (other errors already name the file, the key and the value).
    pub fn naming_flag(self, flag: &str) -> Self {
        match self {
            Error::Io { .. } => {
                Error::Input(format!("{self}; pass an existing, readable file to {flag}"))
            }
            other => other,
        }
    }

    /// Turns a `toml` deserialisation error into one that names the file, line and column.
    pub fn toml(path: impl Into<PathBuf>, text: &str, err: &toml::de::Error) -> Self {
        Self::toml_keyed(path, text, err, &|_| None)
    }

    /// [`Error::toml`], where a value of the wrong type is described by its key: what the
    /// value is, what the key takes and an example of it, from `takes(dotted key)` (the
    /// allowed values and an example, where the caller knows them; otherwise the type that
    /// was expected).
    pub fn toml_keyed(
        path: impl Into<PathBuf>,
        text: &str,
        err: &toml::de::Error,
        takes: &dyn Fn(&str) -> Option<(&'static str, &'static str)>,
    ) -> Self {
        let (line, column) = match err.span() {
            Some(span) => line_col(text, span.start),
            None => (1, 1),
        };
        let raw = err.message().trim();
        let duplicate = raw.starts_with("duplicate key").then(|| {
            let span = err.span().unwrap_or(0..0);
            let key = text.get(span.clone()).unwrap_or("").trim();
            if text[..span.start.min(text.len())].trim_end().ends_with('[') {
                // A table header given twice: its keys belong in one table.
                format!("[{key}] appears twice (duplicate table); merge the two into one [{key}]")
            } else {
                format!("{key} is set twice (duplicate key); keep one of the two")
            }
        });
        if let Some(message) = duplicate {
            return Error::Toml {
                path: path.into(),
                line,
                column,
                message,
            };
        }
        let message = match (err.span(), wrong_type(raw)) {
            (Some(span), Some((found, expected))) => match key_at(text, span.start) {
                Some(key) => {
                    let value = text.get(span.clone()).unwrap_or("").trim();
                    let value: String = value.chars().take(40).collect();
                    match takes(&key) {
                        Some((what, example)) => format!(
                            "{key} = {value} is {found}, but {key} takes {what}; write it as, \
                             for example, {example}"
                        ),
                        None => format!("{key} = {value} is {found}, but {key} takes {expected}"),
                    }
                }
                None => raw.to_string(),
            },
            _ => match nearest_field(raw) {
                Some(near) => format!("{raw}; did you mean `{near}`?"),
                None => raw.to_string(),
            },
        };
        Error::Toml {
            path: path.into(),
            line,
            column,
            message,
        }
    }
}

/// For serde's ``unknown field `drag_coeficient`, expected one of `a`, `b` ``: the expected
/// field nearest the unknown one, when it is a likely typo (at most a third of its letters
/// apart).
fn nearest_field(message: &str) -> Option<&str> {
    let rest = message.strip_prefix("unknown field `")?;
    let (unknown, rest) = rest.split_once('`')?;
    let expected = rest.split_once("expected ")?.1;
    expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|f| (edit_distance(unknown, f), f))
        .filter(|&(d, _)| d <= unknown.len().max(3) / 3)
        .min_by_key(|&(d, _)| d)
        .map(|(_, f)| f)
}

/// Levenshtein distance, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

/// `text`, quoted for a POSIX shell when it needs to be: for the commands that messages tell
/// the user to run.
pub fn shell_quote(text: &str) -> String {
    let plain = !text.is_empty()
        && text
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-./=:,+@%".contains(&b));
    if plain {
        text.to_string()
    } else {
        format!("'{}'", text.replace('\'', r"'\''"))
    }
}

/// From serde's `invalid type: string "x", expected i64`: what was found and what was expected,
/// in words.
fn wrong_type(message: &str) -> Option<(String, String)> {
    let rest = message.strip_prefix("invalid type: ")?;
    let (found, expected) = rest.split_once(", expected ")?;
    let found = [
        ("string", "a string"),
        ("floating point", "a number with a fraction"),
        ("integer", "an integer"),
        ("boolean", "true or false"),
        ("sequence", "a list"),
        ("map", "a table"),
    ]
    .iter()
    .find(|(k, _)| found.starts_with(k))
    .map_or_else(|| found.to_string(), |(_, w)| w.to_string());
    let expected = match expected.trim() {
        "i64" | "u64" | "i32" | "u32" | "usize" => "an integer".to_string(),
        "f64" | "f32" => "a number".to_string(),
        "a boolean" => "true or false".to_string(),
        e => e.to_string(),
    };
    Some((found, expected))
}

/// The dotted key (`output.zstd_level`) whose value holds byte `offset` of a TOML text: the
/// `key =` on that line or the nearest one above it (a list over several lines), under the
/// last `[table]` header before it.
pub(crate) fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let before: Vec<&str> = text[..line_start].lines().collect();
    let this = &text[line_start..offset];
    // A table where a value belongs: the error points at its header, `[sampler]` (or
    // `[a.b]`), which names the key itself.
    if this.trim().is_empty() {
        let header = text[offset..].trim_start().strip_prefix('[');
        if let Some(inner) = header.and_then(|h| h.split(']').next()) {
            if !inner.starts_with('[') && !inner.trim().is_empty() {
                return Some(inner.trim().to_string());
            }
        }
    }
    let key_of = |l: &str| -> Option<String> {
        let l = l.trim_start();
        if l.starts_with('#') || l.starts_with('[') {
            return None;
        }
        let (k, _) = l.split_once('=')?;
        let k = k.trim().trim_matches('"');
        (!k.is_empty() && !k.contains(char::is_whitespace)).then(|| k.to_string())
    };
    let mut key = key_of(this);
    let mut rest = before.as_slice();
    while key.is_none() {
        let (last, init) = rest.split_last()?;
        if last.trim_start().starts_with('[') {
            return None;
        }
        key = key_of(last);
        rest = init;
    }
    let table = rest.iter().rev().find_map(|l| {
        let l = l.trim();
        let inner = l.strip_prefix('[')?.strip_suffix(']')?;
        (!inner.starts_with('[')).then(|| inner.trim().to_string())
    });
    let key = key?;
    Some(match table {
        Some(t) => format!("{t}.{key}"),
        None => key,
    })
}

/// 1-based line and column of a byte offset in `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize) {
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
    fn an_unknown_key_that_is_a_typo_gets_the_nearest_key() {
        let m = "unknown field `drag_coeficient`, expected one of `finish_line_m`, \
                 `drag_coefficient`, `max_time_s`";
        assert_eq!(nearest_field(m), Some("drag_coefficient"));
        let m = "unknown field `sampels`, expected one of `name`, `sampler`, `samples`, `seed`";
        assert_eq!(nearest_field(m), Some("samples"));
        // Nothing close: no guess.
        let m = "unknown field `colour`, expected one of `name`, `sampler`, `seed`";
        assert_eq!(nearest_field(m), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    #[test]
    fn a_value_of_the_wrong_type_is_named_by_its_key() {
        let text = "name = \"x\"\nsamples = \"lots\"\n[output]\n# c\nzstd_level = 1.5\n";
        let err = |t: &str| toml::from_str::<toml::Table>(t).err();
        assert!(err(text).is_none(), "a plain table takes any value");
        assert_eq!(
            key_at(text, text.find("\"lots").unwrap()).as_deref(),
            Some("samples")
        );
        assert_eq!(
            key_at(text, text.find("1.5").unwrap()).as_deref(),
            Some("output.zstd_level")
        );
        let header = "name = \"x\"\n[sampler]\nkind = \"lhs\"\n";
        assert_eq!(
            key_at(header, header.find("[sampler]").unwrap()).as_deref(),
            Some("sampler"),
            "a table where a value belongs is named by its own header"
        );
        let list = "materials = [\n  \"pvc\",\n  3,\n]\n";
        assert_eq!(
            key_at(list, list.find('3').unwrap()).as_deref(),
            Some("materials")
        );
        assert_eq!(
            wrong_type("invalid type: string \"lots\", expected i64"),
            Some(("a string".into(), "an integer".into()))
        );
        assert_eq!(wrong_type("unknown field `x`"), None);
    }

    #[test]
    fn line_col_counts_from_one() {
        assert_eq!(line_col("ab\ncd", 0), (1, 1));
        assert_eq!(line_col("ab\ncd", 4), (2, 2));
    }
}
