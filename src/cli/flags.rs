//! Flags that several commands take, one clap struct each, flattened into every command that
//! takes them, so each is spelled, ranged and explained once.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Duration;

use trainsweep::sweep::Progress;
use trainsweep::{Error, Material, Params, Placement, DEFAULT_DT_S};

/// `--threads N`.
#[derive(Debug, Clone, clap::Args)]
pub struct Threads {
    /// Worker threads [default: every core]; the results are the same for any N.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
}

impl Threads {
    pub fn get(&self) -> Option<usize> {
        self.threads.map(|n| n as usize)
    }
}

/// `--model FILE.toml`.
#[derive(Debug, Clone, clap::Args)]
pub struct ModelFile {
    /// Model file (TOML) overriding fixed parameters, bounds or densities [default: the
    /// built-in model; for a dataset, the model it was made with]; docs/model.md.
    #[arg(long, value_name = "FILE.toml")]
    pub model: Option<PathBuf>,
}

impl ModelFile {
    /// The model of the file, if one was given.
    pub fn load(&self) -> anyhow::Result<Option<Params>> {
        let Some(path) = &self.model else {
            return Ok(None);
        };
        let text = read(path, "--model")?;
        Ok(Some(
            Params::from_toml(path, &text).map_err(|e| quote_line(e, &text))?,
        ))
    }

    /// The model of the file, or the built-in one.
    pub fn load_or_default(&self) -> anyhow::Result<Params> {
        Ok(self.load()?.unwrap_or_default())
    }
}

/// The model and step of a command that reads `dataset`: the dataset's own unless `--model`
/// or `--dt` override them (the step checked against the model).
pub fn dataset_inputs(
    dataset: &Path,
    model: &ModelFile,
    step: &Step,
) -> anyhow::Result<(Params, trainsweep::SimOptions)> {
    Ok(trainsweep::pipeline::dataset_inputs(
        dataset,
        model.load()?,
        model.model.as_deref(),
        step.dt,
        "--dt",
    )?)
}

/// `--dt S`.
#[derive(Debug, Clone, clap::Args)]
pub struct Step {
    /// RK4 step, s [default: 0.006, or for a dataset the sweep's; 1e-5 .. 0.1, at most 10^8
    /// steps up to the model's max_time_s].
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = parse_dt)]
    pub dt: Option<f64>,
}

impl Step {
    /// The step, or the default one.
    pub fn or_default(&self) -> f64 {
        self.dt.unwrap_or(DEFAULT_DT_S)
    }
}

/// A `--dt` value: any number. Its range is checked with the model by
/// [`trainsweep::SimOptions::check`], the one check of a step that every path shares.
fn parse_dt(s: &str) -> Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| {
        format!("not a number; pass a step in seconds in 1e-5 ..= 0.1, e.g. {DEFAULT_DT_S}")
    })
}

/// `--quiet`.
#[derive(Debug, Clone, clap::Args)]
pub struct Quiet {
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

impl Quiet {
    /// Progress lines prefixed with the command's name, or none.
    pub fn observer(&self, command: &str) -> Box<dyn trainsweep::pipeline::Observer> {
        trainsweep::pipeline::observer(self.quiet, command)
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

/// `--material NAME`: any spelling [`Material`] parses.
pub fn parse_material(s: &str) -> Result<Material, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

/// `--placement WHERE`.
pub fn parse_placement(s: &str) -> Result<Placement, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

/// A file the user named with `flag`, read whole; when it cannot be read, the message says
/// which flag to fix.
pub fn read(path: &Path, flag: &str) -> anyhow::Result<String> {
    given(
        std::fs::read_to_string(path).map_err(|e| Error::io(path, e)),
        flag,
    )
}

/// A file the user named with `flag`: when it cannot be read, the message says which flag to
/// fix (the other errors already name the file, the key and the value).
pub fn given<T>(r: trainsweep::Result<T>, flag: &str) -> anyhow::Result<T> {
    r.map_err(|e| match e {
        Error::Io { .. } => anyhow::anyhow!("{e}; pass an existing, readable file to {flag}"),
        other => anyhow::Error::new(other),
    })
}

/// A TOML error with the offending line quoted, so the message names the key and the value
/// even when the parser's own text does not (`invalid type: string "abc", expected f64`).
pub fn quote_line(err: Error, text: &str) -> anyhow::Error {
    if let Error::Toml { line, message, .. } = &err {
        // A missing key has no line of its own (the span is the whole table).
        if message.starts_with("missing field") {
            return anyhow::Error::new(err);
        }
        if let Some(src) = text.lines().nth(line.saturating_sub(1)) {
            let src = src.trim();
            // Not when the message already says it (a value of the wrong type names its key).
            if !src.is_empty() && !message.contains(src) {
                return anyhow::anyhow!("{err} (in `{src}`)");
            }
        }
    }
    anyhow::Error::new(err)
}
