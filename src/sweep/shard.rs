//! Shards: a deterministic share of a sweep's chunks, for job arrays.
//!
//! Shard `i` of `N` (0-based, `--shard i/N`) takes the chunks whose id is `i` modulo `N`, so
//! every shard gets a share of every material, the shards are disjoint, and together they are
//! the whole sweep. A sweep that [shares its points](Plan::shares_points) across materials,
//! and has at least `N` parts (chunks per material), is cut by part instead: shard `i` takes
//! parts `i`, `i + N`, ... of every material, so that each design point is still sampled once
//! for all of them. Each chunk keeps its own file name, so shards written into one directory,
//! or into several that are copied together later, never clash.

use std::fmt;

use crate::error::{Error, Result};

use super::plan::Plan;

/// Shard `index` of `count` (0 <= index < count).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// This shard's number, 0-based: it writes the chunks (or parts, see the module docs)
    /// whose number is `index` modulo `count`.
    pub index: u64,
    /// How many shards the sweep is split into.
    pub count: u64,
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Parses `i/N`, as `--shard` takes it.
    pub fn parse(text: &str) -> Result<Self> {
        let bad = |why: String| Error::InvalidValue {
            what: "--shard".into(),
            value: text.into(),
            reason: why,
        };
        let (i, n) = text.split_once('/').ok_or_else(|| {
            bad("write it as I/N: shard I (0-based) of N, e.g. --shard 0/4 .. --shard 3/4".into())
        })?;
        let i: u64 = i
            .trim()
            .parse()
            .map_err(|_| bad(format!("{i:?} is not a whole number")))?;
        let n: u64 = n
            .trim()
            .parse()
            .map_err(|_| bad(format!("{n:?} is not a whole number")))?;
        Self::new(i, n).map_err(bad)
    }

    fn new(index: u64, count: u64) -> std::result::Result<Self, String> {
        if count == 0 {
            return Err("the number of shards N must be at least 1".into());
        }
        if index >= count {
            return Err(format!(
                "shard {index} does not exist: shards are numbered 0 ..= {} (0-based)",
                count - 1
            ));
        }
        Ok(Shard { index, count })
    }

    /// The shard of a Slurm job-array task: from `SLURM_ARRAY_TASK_ID` and
    /// `SLURM_ARRAY_TASK_COUNT`, with `SLURM_ARRAY_TASK_MIN` and `SLURM_ARRAY_TASK_STEP` (when
    /// set) so that `--array=1-8` or `--array=0-14:2` work too. `None` outside a job array.
    pub fn from_env(get: impl Fn(&str) -> Option<String>) -> Result<Option<Self>> {
        let (Some(id), Some(count)) = (get("SLURM_ARRAY_TASK_ID"), get("SLURM_ARRAY_TASK_COUNT"))
        else {
            return Ok(None);
        };
        let num = |key: &str, v: &str| -> Result<u64> {
            v.trim().parse().map_err(|_| Error::InvalidValue {
                what: format!("environment variable {key}"),
                value: v.into(),
                reason: "is not a whole number; unset it or pass --shard I/N".into(),
            })
        };
        let id = num("SLURM_ARRAY_TASK_ID", &id)?;
        let count = num("SLURM_ARRAY_TASK_COUNT", &count)?;
        let min = match get("SLURM_ARRAY_TASK_MIN") {
            Some(v) => num("SLURM_ARRAY_TASK_MIN", &v)?,
            None => 0,
        };
        let step = match get("SLURM_ARRAY_TASK_STEP") {
            Some(v) => num("SLURM_ARRAY_TASK_STEP", &v)?.max(1),
            None => 1,
        };
        let index = id.checked_sub(min).map(|d| d / step);
        let index = index.ok_or_else(|| Error::InvalidValue {
            what: "environment variable SLURM_ARRAY_TASK_ID".into(),
            value: id.to_string(),
            reason: format!("is below SLURM_ARRAY_TASK_MIN = {min}"),
        })?;
        Self::new(index, count).map(Some).map_err(|why| {
            Error::Input(format!(
                "the Slurm job array gives no valid shard (SLURM_ARRAY_TASK_ID = {id}, \
                 SLURM_ARRAY_TASK_MIN = {min}, SLURM_ARRAY_TASK_STEP = {step}, \
                 SLURM_ARRAY_TASK_COUNT = {count}: {why}); pass --shard I/N to override"
            ))
        })
    }

    /// Whether chunk `id` of `plan` belongs to this shard.
    pub fn owns(&self, plan: &Plan, id: u64) -> bool {
        let parts = plan.chunks_per_material();
        let by_part = plan.shares_points() && parts >= self.count;
        let unit = if by_part { id % parts } else { id };
        unit % self.count == self.index
    }

    /// This shard's chunks of `plan`, ascending.
    pub fn chunks(&self, plan: &Plan) -> Vec<u64> {
        (0..plan.chunks()).filter(|&c| self.owns(plan, c)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn shards_parse_and_refuse_what_does_not_exist() {
        assert_eq!(Shard::parse("2/3").unwrap(), Shard { index: 2, count: 3 });
        for bad in ["3/3", "1", "a/2", "0/0", "-1/2"] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
        let msg = Shard::parse("3/3").unwrap_err().to_string();
        assert!(msg.contains("0 ..= 2"), "{msg}");
    }

    #[test]
    fn slurm_arrays_map_to_shards_whatever_their_first_index_and_step() {
        let env = |pairs: &[(&str, &str)]| {
            let m: HashMap<String, String> = pairs
                .iter()
                .map(|(k, v)| (k.to_string(), v.to_string()))
                .collect();
            move |k: &str| m.get(k).cloned()
        };
        assert_eq!(Shard::from_env(env(&[])).unwrap(), None);
        let s = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ]));
        assert_eq!(s.unwrap(), Some(Shard { index: 2, count: 3 }));
        let s = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]));
        assert_eq!(s.unwrap(), Some(Shard { index: 2, count: 3 }));
        let s = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "5"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ]));
        assert!(s.unwrap_err().to_string().contains("--shard"));
    }

    #[test]
    fn a_screening_sweep_is_cut_by_part_when_it_has_enough_parts() {
        let plan = |keep: &str| {
            let text = format!(
                "sampler = \"lhs\"\nsamples = 20000\nmaterials = [\"pvc\", \"copper\"]\n\
                 [output]\nchunk_rows = 15000\nkeep = \"{keep}\"\n"
            );
            let spec = crate::sweep::Spec::from_toml(std::path::Path::new("s.toml"), &text);
            Plan::new(spec.unwrap(), crate::model::Params::default(), false).unwrap()
        };
        // 3 parts of 2 materials: chunks 0, 1, 2 (pvc) and 3, 4, 5 (copper).
        let shards = |p: &Plan, n: u64| -> Vec<Vec<u64>> {
            (0..n)
                .map(|index| Shard { index, count: n }.chunks(p))
                .collect()
        };
        let feasible = plan("feasible");
        assert_eq!(shards(&feasible, 2), [vec![0, 2, 3, 5], vec![1, 4]]);
        assert_eq!(shards(&feasible, 3), [vec![0, 3], vec![1, 4], vec![2, 5]]);
        // More shards than parts, or every row kept: every N-th chunk.
        assert_eq!(
            shards(&feasible, 4),
            [vec![0, 4], vec![1, 5], vec![2], vec![3]]
        );
        assert_eq!(shards(&plan("all"), 2), [vec![0, 2, 4], vec![1, 3, 5]]);
    }
}
