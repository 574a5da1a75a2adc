//! The inputs several stages share, each one struct for the command line (clap flattens it)
//! and for Python and code (serde fills it): the model file, the RK4 step, the worker threads,
//! and the dataset a stage reads with its completeness check.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::{Material, Params, Placement};
use crate::observe::Observer;
use crate::sim::{SimOptions, DEFAULT_DT_S};
use crate::sweep::{self, ChunkState};

/// `--model FILE.toml`.
#[derive(Debug, Clone, Default, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct ModelFile {
    /// Model file (TOML) overriding fixed parameters, bounds or densities [default: the
    /// built-in model; for a dataset, the model it was made with]; docs/model.md.
    #[arg(long, value_name = "FILE.toml")]
    pub model: Option<PathBuf>,
}

impl ModelFile {
    /// The model of the file, if one was given.
    pub fn load(&self) -> Result<Option<Params>> {
        let Some(path) = &self.model else {
            return Ok(None);
        };
        let text = read(path, "--model")?;
        Params::from_toml(path, &text)
            .map(Some)
            .map_err(|e| e.quoting_line(&text))
    }

    /// The model of the file, or the built-in one.
    pub fn load_or_default(&self) -> Result<Params> {
        Ok(self.load()?.unwrap_or_default())
    }
}

/// A file the user named with `flag`, read whole.
pub(crate) fn read(path: &Path, flag: &str) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::io(path, e).naming_flag(flag))
}

/// A `--material NAME` value: any spelling [`Material`] parses.
pub(crate) fn parse_material(s: &str) -> std::result::Result<Material, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

/// A `--placement WHERE` value.
pub(crate) fn parse_placement(s: &str) -> std::result::Result<Placement, String> {
    s.parse().map_err(|e: Error| e.to_string())
}

/// `--dt S`.
#[derive(Debug, Clone, Copy, Default, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct Step {
    /// RK4 step, s [default: 0.006, or for a dataset the sweep's; 1e-5 .. 0.1, at most 10^8
    /// steps up to the model's max_time_s].
    #[arg(long, value_name = "S", allow_negative_numbers = true, value_parser = parse_dt)]
    #[serde(rename = "dt_s")]
    pub dt: Option<f64>,
}

impl Step {
    /// The step, or the default one.
    pub fn or_default(&self) -> f64 {
        self.dt.unwrap_or(DEFAULT_DT_S)
    }
}

/// A `--dt` value: any number. Its range is checked with the model by
/// [`SimOptions::check`], the one check of a step that every path shares.
fn parse_dt(s: &str) -> std::result::Result<f64, String> {
    s.trim().parse::<f64>().map_err(|_| {
        format!("not a number; pass a step in seconds in 1e-5 ..= 0.1, e.g. {DEFAULT_DT_S}")
    })
}

/// `--threads N`.
#[derive(Debug, Clone, Copy, Default, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct Threads {
    /// Worker threads [default: every core]; the results are the same for any N.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub threads: Option<u32>,
}

impl Threads {
    /// The count, if given.
    pub fn get(&self) -> Option<usize> {
        self.threads.map(|n| n as usize)
    }

    /// Runs `work` with a pool of this many worker threads (every core when not given) for a
    /// stage's parallel work; the threads are joined before this returns, so none outlives the
    /// stage (a Python call returns with its threads gone). Results do not depend on the
    /// number of threads.
    pub fn scoped<R>(&self, work: impl FnOnce(&rayon::ThreadPool) -> Result<R>) -> Result<R> {
        let n = self.get().unwrap_or(0);
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_scoped(|thread| thread.run(), work)
            .map_err(|e| super::pool_error(n, e))?
    }
}

/// The dataset a stage reads (`DATASET`, `--model`, `--dt`, `--allow-incomplete`).
#[derive(Debug, Clone, Default, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct DatasetInput {
    /// The sweep's dataset directory (its --out), e.g. out/default from
    /// `trainsweep sweep sweeps/default.toml`.
    #[arg(value_name = "DATASET")]
    pub dataset: PathBuf,

    /// The model file (`--model`).
    #[command(flatten)]
    #[serde(flatten)]
    pub model: ModelFile,

    /// The RK4 step (`--dt`); by default the sweep's.
    #[command(flatten)]
    #[serde(flatten)]
    pub step: Step,

    /// Read a dataset with missing or corrupt chunk files (a shard still running): its
    /// report says which groups are incomplete [default: refuse, naming them].
    #[arg(long)]
    pub allow_incomplete: bool,
}

/// A dataset opened for reading: the model and step it is read under, and what is missing.
#[derive(Debug, Clone)]
pub struct Dataset {
    /// Its directory.
    pub dir: PathBuf,
    /// The model the dataset is read under: the `--model` file's, or the one it was made with.
    pub params: Params,
    /// Integration options: the `--dt` step, or the sweep's.
    pub sim: SimOptions,
    /// What is missing or corrupt (`None`: every chunk of its sweep is there and valid).
    pub incomplete: Option<Incomplete>,
    /// The chunk files to read: the valid ones.
    pub files: Vec<(Material, PathBuf)>,
}

/// The chunk files a dataset lacks, and the groups they hold.
#[derive(Debug, Clone, PartialEq)]
pub struct Incomplete {
    /// Chunk files of the sweep.
    pub chunks: u64,
    /// Missing ones, relative to the dataset (`material=pvc/part-00003.parquet`).
    pub missing: Vec<String>,
    /// Corrupt ones, with why.
    pub corrupt: Vec<String>,
    /// The material and placement groups with rows in them.
    pub groups: Vec<(Material, Placement)>,
}

impl Incomplete {
    /// The report's first line: `WARNING: refined from an incomplete dataset ...`.
    pub fn warning(&self, done: &str) -> String {
        format!(
            "WARNING: {done} from an incomplete dataset (--allow-incomplete): {}; those rows \
             were not read.",
            self.describe()
        )
    }

    /// As a JSON object (`missing`, `corrupt`, `chunks`, `groups`).
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::json!({
            "chunks": self.chunks,
            "missing": self.missing,
            "corrupt": self.corrupt,
            "groups": self.groups.iter().map(|(m, pl)| [m.name(), pl.name()]).collect::<Vec<_>>(),
        })
    }

    /// One sentence: how many chunks of which groups are not there.
    pub fn describe(&self) -> String {
        let groups: Vec<String> = self
            .groups
            .iter()
            .map(|(m, pl)| format!("{m}/{pl}"))
            .collect();
        let mut files: Vec<&str> = self.missing.iter().map(String::as_str).collect();
        files.extend(self.corrupt.iter().map(String::as_str));
        let shown = files.len().min(5);
        format!(
            "{} of its {} chunk files {} missing or corrupt ({}{}), holding rows of {}",
            files.len(),
            self.chunks,
            if files.len() == 1 { "is" } else { "are" },
            files[..shown].join(", "),
            if files.len() > shown { ", ..." } else { "" },
            groups.join(", ")
        )
    }
}

impl DatasetInput {
    /// The dataset in `dir`, read under its own model and step.
    pub fn of(dir: &Path) -> Self {
        DatasetInput {
            dataset: dir.to_path_buf(),
            ..DatasetInput::default()
        }
    }

    /// Reads the dataset's model and step (its files' footers) unless `--model` or `--dt`
    /// override them, checks the step against the model, and surveys its chunk files: an
    /// incomplete dataset is refused unless `allow_incomplete` (then it is said on `obs`).
    pub fn open(&self, obs: &dyn Observer) -> Result<Dataset> {
        let dir = &self.dataset;
        let info = crate::store::dataset_model(dir)?;
        let model = self.model.load()?;
        let params = model.unwrap_or(info.params);
        let sim = SimOptions::with_dt(self.step.dt.unwrap_or(info.dt_s));
        let field = match (self.step.dt, &self.model.model) {
            (Some(_), None) => "--dt".to_string(),
            (Some(_), Some(m)) => format!("--dt (with --model {})", m.display()),
            (None, _) => format!("{}: the sweep's dt_s", info.file.display()),
        };
        sim.check(&params, &field)?;
        let (files, incomplete) = survey(dir, obs)?;
        match &incomplete {
            Some(inc) if !self.allow_incomplete => {
                return Err(Error::File {
                    path: dir.clone(),
                    message: format!(
                        "the dataset is incomplete: {}; a stage reading it would leave those \
                         rows out. Finish the sweep (run its spec again with --resume into this \
                         directory, or wait for the shards still running; `trainsweep verify \
                         {}` lists what is missing), or pass --allow-incomplete to read what is \
                         there",
                        inc.describe(),
                        dir.display()
                    ),
                })
            }
            Some(inc) => obs.note(&format!(
                "warning: {}: reading an incomplete dataset: {}\n",
                dir.display(),
                inc.describe()
            )),
            None => {}
        }
        Ok(Dataset {
            dir: dir.clone(),
            params,
            sim,
            incomplete,
            files,
        })
    }
}

/// Chunk files with their materials.
type ChunkFiles = Vec<(Material, PathBuf)>;

/// The valid chunk files of `dir` and what of its sweep it lacks, from the files' footers (the
/// data's checksums are not read); stops when `obs` asks.
fn survey(dir: &Path, obs: &dyn Observer) -> Result<(ChunkFiles, Option<Incomplete>)> {
    let plan = sweep::plan_of_dataset(dir)?;
    let s = match sweep::survey(&plan, dir, &|_| false, &|| obs.stop().is_some()) {
        // The survey's stop says signal 0: the observer knows which.
        Err(e @ Error::Interrupted { .. }) => {
            return Err(crate::observe::check(obs).err().unwrap_or(e))
        }
        r => r?,
    };
    let name = |id: u64| {
        let c = plan.chunk(id);
        format!("material={}/part-{:05}.parquet", c.material.name(), c.part)
    };
    let (mut missing, mut corrupt, mut groups) = (Vec::new(), Vec::new(), Vec::new());
    let mut files = Vec::new();
    for (id, st) in s.states.iter().enumerate() {
        let id = id as u64;
        match st {
            ChunkState::Valid(_) => {
                let c = plan.chunk(id);
                files.push((
                    c.material,
                    crate::store::chunk_path(dir, c.material, c.part),
                ));
                continue;
            }
            ChunkState::Missing => missing.push(name(id)),
            ChunkState::Corrupt { reason, .. } => corrupt.push(format!("{} ({reason})", name(id))),
        }
        let material = plan.chunk(id).material;
        for &pl in &plan.spec.placements {
            if !groups.contains(&(material, pl)) {
                groups.push((material, pl));
            }
        }
    }
    if missing.is_empty() && corrupt.is_empty() {
        return Ok((files, None));
    }
    let incomplete = Incomplete {
        chunks: plan.chunks(),
        missing,
        corrupt,
        groups,
    };
    Ok((files, Some(incomplete)))
}
