//! The package's two exception types and the engine's errors as them.

use std::panic::{catch_unwind, AssertUnwindSafe};

use pyo3::create_exception;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::PyErr;

use trainsweep::Error;

create_exception!(
    trainsweep,
    TrainsweepError,
    PyValueError,
    "Bad input: the message names the column or field, the row, the value and the fix (the CLI's exit code 2)."
);
create_exception!(
    trainsweep,
    InternalError,
    PyRuntimeError,
    "A bug in trainsweep, not the input's fault (the CLI's exit code 70)."
);

/// The engine's error as the Python exception of its kind, with the CLI's message, its
/// flags named as this package's keywords.
pub fn py_err(e: Error) -> PyErr {
    let message = keywords(&e.to_string());
    if e.exit_code() == trainsweep::error::EXIT_INTERNAL {
        InternalError::new_err(message)
    } else {
        TrainsweepError::new_err(message)
    }
}

/// The command line's flags that the engine's messages name as a fix, and the keyword
/// arguments that do the same here.
const FLAGS: [(&str, &str); 21] = [
    ("--allow-out-of-bounds", "allow_out_of_bounds=True"),
    ("--allow-incomplete", "allow_incomplete=True"),
    ("--check-samples", "check_samples="),
    ("--reduced-check-samples", "reduced_check_samples="),
    ("--check-box", "check_box="),
    ("--cross-seeds", "cross_seeds="),
    ("--catalogue", "catalogue="),
    ("--draws", "draws="),
    ("--seed", "seed="),
    ("--gauge-psi", "gauge_psi="),
    ("--cr-rel", "cr_rel="),
    ("--cd-rel", "cd_rel="),
    ("--mu-rel", "mu_rel="),
    ("--resume", "resume=True"),
    ("--threads", "threads="),
    ("--shard", "shard="),
    ("--model", "model="),
    ("--top", "top="),
    ("--out", "out="),
    ("--yes", "yes=True"),
    ("--dt", "dt_s="),
];

/// `message` with each of [`FLAGS`] (a whole flag, not a prefix of a longer one) replaced
/// outside its code spans (`python/tests`: `test_messages_name_keywords_not_flags`).
fn keywords(message: &str) -> String {
    // A code span (`trainsweep verify DIR --print-spec`) is a shell command: it keeps its flags.
    message
        .split('`')
        .enumerate()
        .map(|(i, part)| {
            if i % 2 == 1 {
                part.to_string()
            } else {
                keywords_in(part)
            }
        })
        .collect::<Vec<_>>()
        .join("`")
}

/// [`keywords`] of text outside code spans, in Python's words: `--gauge-psi = -1` reads
/// `gauge_psi = -1`, `pass e.g. --gauge-psi 1` reads `pass e.g. gauge_psi=1`, and a flag
/// named alone reads as its keyword argument (`resume=True`, `out=`).
fn keywords_in(text: &str) -> String {
    let mut out = text.to_string();
    for (flag, keyword) in FLAGS {
        let name = keyword.split('=').next().unwrap_or(keyword);
        let mut from = 0;
        while let Some(at) = out[from..].find(flag).map(|i| from + i) {
            let end = at + flag.len();
            let rest = &out[end..];
            if rest.starts_with(|c: char| c.is_ascii_alphanumeric() || c == '-') {
                from = end; // a longer flag
                continue;
            }
            let value_follows = keyword.ends_with('=')
                && rest.starts_with(' ')
                && rest[1..].starts_with(|c: char| {
                    c.is_ascii_digit() || c.is_ascii_uppercase() || "-./'\"".contains(c)
                });
            let (cut, with) = if rest.starts_with(" = ") {
                (end, name) // the value it was given
            } else if value_follows {
                (end + 1, keyword) // the value to give
            } else {
                (end, keyword)
            };
            out.replace_range(at..cut, with);
            from = at + with.len();
        }
    }
    out
}

/// Bad input found by this module.
pub fn bad(message: String) -> PyErr {
    TrainsweepError::new_err(message)
}

/// Runs `f`, turning a panic into [`Error::Internal`] instead of unwinding into Python. A
/// kernel path forced by `TRAINSWEEP_KERNEL` that this CPU lacks is the caller's error, said
/// first (as the CLI says it).
pub fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, Error>) -> Result<T, Error> {
    trainsweep::KernelPath::from_env()?;
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let msg = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".to_string());
            Err(Error::Internal(format!("{what} panicked: {msg}")))
        }
    }
}

/// Whether `e` is (or wraps) the engine's [`Error::Interrupted`].
pub fn is_interrupted(e: &Error) -> bool {
    match e {
        Error::Context { inner, .. } => is_interrupted(inner),
        e => matches!(e, Error::Interrupted { .. }),
    }
}
