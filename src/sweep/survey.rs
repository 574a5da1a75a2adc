//! What a dataset directory holds of a plan: per chunk, valid, missing or corrupt.
//!
//! A chunk file is **valid** when its footer reads, carries this sweep's identity and spec
//! hash, names the chunk's material, number and index range, records counts for exactly the
//! chunk's rows, holds the number of rows those counts say it keeps, and (for a deep check) its
//! bytes match the CRC-32 the footer records. A file of a *different* sweep is not a corrupt
//! chunk but an error: the directory is refused with the keys that differ. Resume, `verify`,
//! `summary` and the check after a run all go through [`survey`]; resume and `verify` check
//! the data checksums too, `summary` and the check after a run (of files just written and
//! synced) read the footers only.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::group::{groups_from_footer, Group};
use super::plan::Plan;
use super::spec::Keep;
use crate::error::{Error, Result};
use crate::store::{self, dataset, Footer};

/// Takes over the file settings of the dataset `plan` resumes: when the first readable chunk
/// file in the plan's directory belongs to the same sweep except for the keys that change only
/// how files are written (`dataset::KEYS_THAT_CHANGE_ONLY_THE_FILES`: compression, zstd
/// level, row group size), the plan writes the rest of the dataset with the file's settings, so
/// that a dataset is written alike throughout and a resumed run equals an uninterrupted one
/// byte for byte. This is what lets a dataset started with other defaults (zstd level 1 and
/// row groups of 1,048,576 rows before this engine's writer defaults) resume.
///
/// Returns a note for the user when a setting was taken over; `None` when nothing changed (no
/// dataset yet, the same settings, or a different sweep, which [`survey`] then refuses).
pub fn adopt_file_settings(plan: &mut Plan) -> Result<Option<String>> {
    let dir = plan.spec.output.dir.clone();
    let listing = match store::list(&dir) {
        Ok(l) => l,
        // Not a dataset (or not there): the survey says so.
        Err(_) => return Ok(None),
    };
    let ours = plan.identity();
    for (_, _, path) in &listing.files {
        let Ok(footer) = store::read_footer(path) else {
            continue;
        };
        if dataset::check_metadata(&footer).is_err() {
            continue;
        }
        let Some(theirs) = footer.identity() else {
            continue;
        };
        let diffs = theirs.differences(&ours);
        if !dataset::only_file_settings_differ(&diffs) {
            return Ok(None);
        }
        let spec = super::spec::Spec::from_toml(path, &theirs.spec)?;
        let mine = plan.spec.output.clone();
        plan.spec.output.compression = spec.output.compression;
        plan.spec.output.row_group_rows = spec.output.row_group_rows;
        if !theirs.differences(&plan.identity()).is_empty() {
            // Not reachable with today's keys; leave the refusal to the survey.
            plan.spec.output = mine;
            return Ok(None);
        }
        return Ok(Some(format!(
            "note: {} was written with other file settings (the dataset's -> the spec's: {}); \
             the rest of it is written with the dataset's, so that its files are alike",
            dir.display(),
            diffs.join("; ")
        )));
    }
    Ok(None)
}

/// A valid chunk file.
#[derive(Debug, Clone, PartialEq)]
pub struct ChunkInfo {
    /// Its path.
    pub path: PathBuf,
    /// Rows it holds.
    pub rows: u64,
    /// Its size (bytes).
    pub bytes: u64,
    /// Its counts, one group per placement of the spec.
    pub groups: Vec<Group>,
}

/// The state of one chunk of a plan in a directory.
#[derive(Debug, Clone, PartialEq)]
pub enum ChunkState {
    /// No file.
    Missing,
    /// A complete file of this chunk.
    Valid(ChunkInfo),
    /// A file with the chunk's name that is not a valid file of it, and why.
    Corrupt { path: PathBuf, reason: String },
}

impl ChunkState {
    /// Whether the chunk is done.
    pub fn is_valid(&self) -> bool {
        matches!(self, ChunkState::Valid(_))
    }
}

/// Every chunk of a plan, in chunk-id order, and the temporary files left by stopped runs.
#[derive(Debug, Clone)]
pub struct Survey {
    /// The state of chunk `id`, at index `id`.
    pub states: Vec<ChunkState>,
    /// Temporary files of unfinished chunks: chunk id and path.
    pub stale: Vec<(u64, PathBuf)>,
}

impl Survey {
    /// Chunk ids in each state: (valid, missing, corrupt).
    pub fn counts(&self) -> (u64, u64, u64) {
        let (mut v, mut m, mut c) = (0, 0, 0);
        for s in &self.states {
            match s {
                ChunkState::Valid(_) => v += 1,
                ChunkState::Missing => m += 1,
                ChunkState::Corrupt { .. } => c += 1,
            }
        }
        (v, m, c)
    }

    /// Whether every chunk is valid.
    pub fn complete(&self) -> bool {
        self.states.iter().all(ChunkState::is_valid)
    }
}

/// Why a footer is not a valid footer of `chunk`, if it is not.
fn check_footer(
    plan: &Plan,
    hash: &str,
    chunk_id: u64,
    footer: &Footer,
) -> std::result::Result<Vec<Group>, String> {
    let chunk = plan.chunk(chunk_id);
    let want = |key: &str, value: String| -> std::result::Result<(), String> {
        match footer.get(key) {
            Some(v) if v == value => Ok(()),
            Some(v) => Err(format!("its footer has {key} = {v:?}, expected {value:?}")),
            None => Err(format!("its footer has no {key}")),
        }
    };
    // The identity was compared by the caller; the hash is checked on its own too.
    want(dataset::META_SPEC_HASH, hash.to_string())?;
    want(dataset::META_MATERIAL, chunk.material.name().to_string())?;
    want(dataset::META_CHUNK, chunk.part.to_string())?;
    want(
        dataset::META_INDEX_RANGE,
        format!("{}..{}", chunk.index.start, chunk.index.end),
    )?;
    let text = footer
        .get(dataset::META_GROUPS)
        .ok_or("its footer has no chunk counts (trainsweep.groups)")?;
    let groups = groups_from_footer(chunk.material, text)
        .map_err(|e| format!("its chunk counts do not parse: {e}"))?;
    let placements: Vec<_> = groups.iter().map(|g| g.placement).collect();
    if placements != plan.spec.placements {
        return Err("its chunk counts are not one per placement of the spec".into());
    }
    let designs: u64 = groups.iter().map(|g| g.designs).sum();
    let rows = chunk.rows.end - chunk.rows.start;
    if designs != rows {
        return Err(format!(
            "its counts cover {designs} rows, the chunk has {rows}"
        ));
    }
    let kept = match plan.spec.output.keep {
        Keep::All => rows,
        Keep::Feasible => groups.iter().map(|g| g.feasible).sum(),
        Keep::Top(k) => {
            let ki = plan.spec.output.infeasible_k;
            groups
                .iter()
                .map(|g| g.feasible.min(k) + (g.designs - g.feasible).min(ki))
                .sum()
        }
    };
    if footer.rows != kept {
        return Err(format!(
            "it holds {} rows, its counts say it keeps {kept} (keep = {})",
            footer.rows,
            plan.spec.output.keep.name()
        ));
    }
    Ok(groups)
}

/// Surveys `dir` for `plan`: the state of every chunk. Files whose chunk `deep(id)` is true
/// also have their bytes checked against their checksum (this reads them whole, in parallel).
///
/// Errors: `dir` is not a dataset, or holds files of a different sweep (the message lists the
/// keys that differ).
///
/// `cancel` is polled before each file: when it turns true the survey stops with
/// [`Error::Interrupted`] (signal 0: the caller knows which).
pub fn survey(
    plan: &Plan,
    dir: &Path,
    deep: &(dyn Fn(u64) -> bool + Sync),
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<Survey> {
    let listing = store::list(dir)?;
    let identity = plan.identity();
    let hash = identity.hash();
    let per = plan.chunks_per_material();
    let chunk_id = |m: crate::model::Material, part: u64| -> Option<u64> {
        let mi = plan.spec.materials.iter().position(|&x| x == m)? as u64;
        (part < per).then_some(mi * per + part)
    };
    let mut states = vec![ChunkState::Missing; plan.chunks() as usize];
    let checked: Vec<Result<Option<(u64, ChunkState)>>> = listing
        .files
        .par_iter()
        .map(|(m, part, path)| {
            if cancel() {
                return Err(Error::Interrupted {
                    signal: 0,
                    done: 0,
                    total: 0,
                });
            }
            let Some(id) = chunk_id(*m, *part) else {
                // A file outside the plan's chunks is not ours to redo, unless it is of
                // another sweep altogether (then that is the error).
                if let Ok(f) = store::read_footer(path) {
                    if dataset::check_metadata(&f).is_ok() {
                        if let Some(theirs) = f.identity() {
                            let diffs = theirs.differences(&identity);
                            if !diffs.is_empty() {
                                return Err(dataset::different_sweep(dir, path, &diffs));
                            }
                        }
                    }
                }
                return Err(Error::File {
                    path: dir.to_path_buf(),
                    message: format!(
                        "{} is not a chunk of this sweep (it has materials {} and {per} chunk(s) \
                         per material); remove it or choose another --out",
                        path.display(),
                        plan.spec
                            .materials
                            .iter()
                            .map(|m| m.name())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            };
            let state = check_file(plan, dir, &identity, &hash, id, path, deep(id))?;
            Ok(Some((id, state)))
        })
        .collect();
    for c in checked {
        if let Some((id, state)) = c? {
            states[id as usize] = state;
        }
    }
    let stale = listing
        .stale
        .into_iter()
        .filter_map(|(m, part, p)| chunk_id(m, part).map(|id| (id, p)))
        .collect();
    Ok(Survey { states, stale })
}

/// The state of the file `path` of chunk `id`, its data checked against its checksum too when
/// `deep`. Errors: the file is of a different sweep (the message lists the keys that differ).
fn check_file(
    plan: &Plan,
    dir: &Path,
    identity: &store::Identity,
    hash: &str,
    id: u64,
    path: &Path,
    deep: bool,
) -> Result<ChunkState> {
    let footer = store::read_footer(path);
    // A footer whose text was changed is corrupt, whatever it says.
    let meta_ok = footer.as_ref().map_or(Ok(()), dataset::check_metadata);
    if let (Ok(f), Ok(())) = (&footer, &meta_ok) {
        if let Some(theirs) = f.identity() {
            let diffs = theirs.differences(identity);
            if !diffs.is_empty() {
                return Err(dataset::different_sweep(dir, path, &diffs));
            }
        }
    }
    let corrupt = |reason: String| ChunkState::Corrupt {
        path: path.to_path_buf(),
        reason,
    };
    Ok(match footer {
        Err(e) => corrupt(format!("its footer cannot be read ({e})")),
        Ok(_) if meta_ok.is_err() => corrupt(meta_ok.unwrap_err()),
        Ok(f) if f.identity().is_none() => {
            corrupt("its footer is not a trainsweep chunk footer".into())
        }
        Ok(f) => match check_footer(plan, hash, id, &f) {
            Err(reason) => corrupt(reason),
            Ok(groups) => {
                let data = if deep {
                    dataset::check_data(path, &f)
                } else {
                    Ok(())
                };
                match data {
                    Err(reason) => corrupt(reason),
                    Ok(()) => ChunkState::Valid(ChunkInfo {
                        path: path.to_path_buf(),
                        rows: f.rows,
                        bytes: std::fs::metadata(path).map_or(0, |m| m.len()),
                        groups,
                    }),
                }
            }
        },
    })
}

/// The state of chunk `id` of `plan` in its output directory now, its data checked too: what a
/// run asks of a chunk it has just claimed, which another run may have written meanwhile.
pub(crate) fn chunk_state(plan: &Plan, id: u64) -> Result<ChunkState> {
    let dir = &plan.spec.output.dir;
    let chunk = plan.chunk(id);
    let path = store::chunk_path(dir, chunk.material, chunk.part);
    if !path.is_file() {
        return Ok(ChunkState::Missing);
    }
    let identity = plan.identity();
    let hash = identity.hash();
    check_file(plan, dir, &identity, &hash, id, &path, true)
}

/// Compresses sorted chunk ids into ranges for messages: `0-3, 7, 9-12`.
pub fn ranges(ids: &[u64]) -> String {
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    out.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_compress_runs() {
        assert_eq!(ranges(&[0, 1, 2, 3, 7, 9, 10]), "0-3, 7, 9-10");
        assert_eq!(ranges(&[]), "");
        assert_eq!(ranges(&[5]), "5");
    }
}
