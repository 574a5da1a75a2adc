//! Flags that several commands take, one clap struct each, flattened into every command that
//! takes them, so each is spelled, ranged and explained once.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

use trainsweep::sweep::Progress;

pub use trainsweep::pipeline::{ModelFile, Threads};

/// `--quiet`.
#[derive(Debug, Clone, clap::Args)]
pub struct Quiet {
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

impl Quiet {
    /// Progress lines prefixed with the command's name (or none), stopped by the first
    /// SIGINT or SIGTERM; a stopped stage writes nothing, so the same command starts it again.
    pub fn observer(&self, command: &str) -> anyhow::Result<super::signals::Watch> {
        super::signals::Watch::install(
            self.quiet,
            command,
            &format!(
                "some of this {command}'s files may not be written (each one is written whole); \
                 run the same command again"
            ),
        )
    }
}

/// The progress display for `quiet` and `log_every`: a bar on a terminal, lines in a log.
pub fn progress(quiet: bool, log_every: f64) -> anyhow::Result<Progress> {
    if !(log_every.is_finite() && log_every > 0.0) {
        anyhow::bail!(
            "--log-every {log_every}: give a positive number of seconds between progress lines"
        );
    }
    Ok(if quiet {
        Progress::Hidden
    } else if std::io::stderr().is_terminal() {
        Progress::Bar
    } else {
        Progress::Log(Duration::from_secs_f64(log_every))
    })
}

/// `--out DIR`.
#[derive(Debug, Clone, clap::Args)]
pub struct Out {
    /// Output directory, created [default: out/COMMAND; for sweep, the spec's output.dir].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

impl Out {
    /// The directory, or `out/<command>`.
    pub fn dir(&self, command: &str) -> PathBuf {
        self.out
            .clone()
            .unwrap_or_else(|| Path::new("out").join(command))
    }
}

/// A file the user named with `flag`: when it cannot be read, the message says which flag to
/// fix (the other errors already name the file, the key and the value).
pub fn given<T>(r: trainsweep::Result<T>, flag: &str) -> anyhow::Result<T> {
    Ok(r.map_err(|e| e.naming_flag(flag))?)
}
