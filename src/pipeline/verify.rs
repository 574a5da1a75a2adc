//! What a dataset directory holds: [`verify`] checks every chunk of its sweep (present and
//! valid, missing, or corrupt), [`rebuild_summary`] rebuilds the per-material summary from the
//! files' footers alone.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::inputs::ModelFile;
use crate::error::{Error, Result};
use crate::store;
use crate::sweep::{self, survey, ChunkState, Plan, Spec, Summary, Survey};

/// The dataset to check, and the sweep it should hold: `trainsweep verify` and `summary`
/// flatten it into their arguments.
#[derive(Debug, Clone, Default, PartialEq, clap::Args, Serialize, Deserialize)]
#[serde(default)]
pub struct VerifyConfig {
    /// The dataset directory (the union of shards, or one shard's share of it).
    pub dir: PathBuf,

    /// Use this spec instead of the one in the files' footers (needed when no file is
    /// readable).
    #[arg(long, value_name = "SPEC")]
    pub spec: Option<PathBuf>,

    /// Model file (TOML) that goes with --spec.
    #[arg(long, value_name = "FILE.toml", requires = "spec")]
    pub model: Option<PathBuf>,
}

impl VerifyConfig {
    /// The plan of the sweep the directory should hold, after checking that it exists and is
    /// a dataset (`command` names the command in the message for a `run` directory).
    pub fn plan(&self, command: &str) -> Result<Plan> {
        let dir = &self.dir;
        if !dir.is_dir() {
            return Err(Error::Input(
                "no such directory; give the dataset directory a sweep wrote (its --out or \
                 output.dir)"
                    .into(),
            ));
        }
        let sweep_of_run = dir.join("sweep");
        if sweep_of_run.is_dir() && dir.join("report.md").is_file() {
            return Err(Error::Input(format!(
                "this is the output of `trainsweep run`, not a dataset: its sweep's dataset is \
                 {} (`trainsweep {command} {}`)",
                sweep_of_run.display(),
                sweep_of_run.display()
            )));
        }
        let Some(spec) = &self.spec else {
            return sweep::plan_of_dataset(dir);
        };
        let params = ModelFile {
            model: self.model.clone(),
        }
        .load_or_default()?;
        let mut spec = Spec::from_file(spec).map_err(|e| e.naming_flag("--spec"))?;
        spec.output.dir = dir.clone();
        let mut plan = Plan::new(spec, params, true)?;
        // The file settings do not change the data: check it against the dataset's.
        sweep::adopt_file_settings(&mut plan)?;
        Ok(plan)
    }
}

/// One corrupt chunk file and why.
#[derive(Debug, Clone, Serialize)]
pub struct Corrupt {
    /// The chunk file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub reason: String,
}

/// What [`verify`] found. The fields are in the order of the JSON object (`verify --json`).
#[derive(Debug, Clone, Serialize)]
pub struct Verification {
    /// Chunk files of the sweep.
    pub chunks: u64,
    /// Every chunk is present and valid.
    pub complete: bool,
    /// The chunk files that fail to read or check, and why.
    pub corrupt: Vec<Corrupt>,
    /// Whether the data checksums were checked (not only the footers).
    pub data_checked: bool,
    /// The dataset directory checked.
    pub dir: PathBuf,
    /// The missing chunk files, relative to the dataset (`material=pvc/part-00003.parquet`).
    pub missing: Vec<String>,
    /// The missing chunks' numbers.
    #[serde(skip)]
    pub missing_ids: Vec<u64>,
    /// Hash (hex) of everything that determines the data, as in the chunk files' footers.
    pub spec_hash: String,
    /// The sweep's name.
    pub sweep: String,
    /// A stopped run's temporary files (`--resume` removes them).
    pub unfinished_temporary_files: Vec<PathBuf>,
    /// Present and valid chunk files.
    pub valid: u64,
}

/// `material=pvc/part-00003.parquet`, relative to the dataset.
fn chunk_name(plan: &Plan, id: u64) -> String {
    let c = plan.chunk(id);
    format!("material={}/part-{:05}.parquet", c.material.name(), c.part)
}

/// Checks every chunk of `plan` in `dir`: footers, identity, counts, row count and (when
/// `deep`) the CRC-32 of the data.
///
/// ```no_run
/// use trainsweep::pipeline::{self, VerifyConfig};
/// let config = VerifyConfig { dir: "out/smoke".into(), ..VerifyConfig::default() };
/// let v = pipeline::verify(&config, true).unwrap();
/// print!("{}", v.text());
/// ```
pub fn verify(config: &VerifyConfig, deep: bool) -> Result<Verification> {
    let plan = &config.plan("verify")?;
    let dir = &config.dir;
    let s = survey(plan, dir, &|_| deep, &|| false)?;
    let (valid, _, _) = s.counts();
    let mut missing_ids = Vec::new();
    let mut corrupt = Vec::new();
    for (id, st) in s.states.iter().enumerate() {
        match st {
            ChunkState::Missing => missing_ids.push(id as u64),
            ChunkState::Corrupt { path, reason } => corrupt.push(Corrupt {
                path: path.clone(),
                reason: reason.to_string(),
            }),
            ChunkState::Valid(_) => {}
        }
    }
    Ok(Verification {
        chunks: plan.chunks(),
        complete: s.complete(),
        corrupt,
        data_checked: deep,
        dir: dir.to_path_buf(),
        missing: missing_ids.iter().map(|&c| chunk_name(plan, c)).collect(),
        missing_ids,
        spec_hash: plan.identity().hash(),
        sweep: plan.spec.name.clone(),
        unfinished_temporary_files: s.stale.iter().map(|(_, p)| p.clone()).collect(),
        valid,
    })
}

impl Verification {
    /// The human report.
    pub fn text(&self) -> String {
        let mut t = format!(
            "dataset {}: sweep {:?} (spec hash {}), {} chunk files\n  valid    {}{}\n  \
             missing  {}\n  corrupt  {}\n",
            self.dir.display(),
            self.sweep,
            self.spec_hash,
            self.chunks,
            self.valid,
            if self.data_checked {
                ""
            } else {
                " (footers only, --quick)"
            },
            self.missing.len(),
            self.corrupt.len()
        );
        if !self.missing.is_empty() {
            t.push_str(&format!(
                "missing chunk files ({} {} of the sweep, numbered material after \
                 material):\n",
                if self.missing_ids.len() == 1 {
                    "chunk"
                } else {
                    "chunks"
                },
                survey::ranges(&self.missing_ids)
            ));
            for name in self.missing.iter().take(20) {
                t.push_str(&format!("  {name}\n"));
            }
            if self.missing.len() > 20 {
                t.push_str(&format!("  ... and {} more\n", self.missing.len() - 20));
            }
        }
        for c in &self.corrupt {
            t.push_str(&format!("corrupt: {}: {}\n", c.path.display(), c.reason));
        }
        if !self.unfinished_temporary_files.is_empty() {
            t.push_str(&format!(
                "unfinished temporary files: {} (a stopped run's; --resume removes them)\n",
                self.unfinished_temporary_files.len()
            ));
        }
        t.push_str(if self.complete {
            "complete: every chunk is present and valid\n"
        } else {
            "incomplete: run the sweep again with --resume to write the missing and corrupt \
             chunks (`trainsweep verify DIR --print-spec > spec.toml` gives its spec, and \
             --print-model its model)\n"
        });
        t
    }
}

/// The per-material summary rebuilt from the footers of the dataset's chunk files, with the
/// survey it came from. When the dataset is complete, its summary file is written too.
pub fn rebuild_summary(config: &VerifyConfig) -> Result<(Summary, Survey)> {
    let plan = &config.plan("summary")?;
    let dir = &config.dir;
    let s = survey(plan, dir, &|_| false, &|| false)?;
    let all: Vec<u64> = (0..plan.chunks()).collect();
    let summary = sweep::summarize(plan, &s, &all);
    if s.complete() {
        summary.write(&store::summary_path(dir))?;
    }
    Ok((summary, s))
}
