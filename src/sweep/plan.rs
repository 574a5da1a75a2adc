//! The plan: a validated spec with its model, sampler and the layout of its index space.
//!
//! For each material (in Table 3 order) the sweep has `R = N x P` rows (N design points, P
//! placements). The rows come in **blocks** of `Q = BATCH_ROWS / P` design points: block `k`
//! holds points `kQ .. kQ + q` (q = Q, or fewer in the last block) with the first placement,
//! then the same points with the next placement, and so on. So row `r` is, with
//! `k = r / (QP)`, `o = r % (QP)`: placement `o / q`, design point `kQ + o % q`. (Each column
//! then repeats a run of q values rather than every value twice, which zstd encodes about
//! twice as fast, measured.) The global index of row `r` of the `m`-th material of the sweep is
//! `g = m R + r`. Each material's rows are cut into fixed **chunks** of `chunk_rows` rows (the
//! last one shorter), and each chunk is one Parquet file. Chunks are cut into **batches** of at
//! most [`BATCH_ROWS`] rows, the unit of work of one thread. All of this is arithmetic on
//! indices: no table grows with the sweep, and chunk `c` can be computed on its own.

use std::ops::Range as Span;

use crate::error::{Error, Result};
use crate::model::{Bounds, Material, Params, Placement};
use crate::sample::{Grid, Lhs, Sampler, Sobol};
use crate::sim::SimOptions;
use crate::store::Identity;

use super::spec::{Keep, SamplerSpec, Spec};

/// Rows per batch: the unit of work handed to one thread and to the writer.
pub const BATCH_ROWS: u64 = 8192;

/// A chunk: one file's share of the index space.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// The chunk's number across the whole sweep.
    pub id: u64,
    /// Its material.
    pub material: Material,
    /// Its number within the material (the `part-NNNNN` of the file name).
    pub part: u64,
    /// Its rows within the material's index space.
    pub rows: Span<u64>,
    /// Its range of the sweep's global index space.
    pub index: Span<u64>,
}

/// A batch: a slice of one chunk.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Batch {
    /// The batch's number across the whole sweep (batches are written in this order).
    pub id: u64,
    /// The chunk it belongs to.
    pub chunk: u64,
    /// Its material.
    pub material: Material,
    /// Its rows within the material's index space.
    pub rows: Span<u64>,
    /// Whether it is the last batch of its chunk.
    pub last_in_chunk: bool,
}

/// Everything a sweep needs, validated.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The spec.
    pub spec: Spec,
    /// The model.
    pub params: Params,
    /// The sweep's bounds (the model's with the spec's overrides).
    pub bounds: Bounds,
    /// The sampler over those bounds.
    pub sampler: Sampler,
    /// Kernel options.
    pub sim: SimOptions,
    /// The engine version the data are made by: this build's, or a dataset's own when the
    /// plan was read from its footers (so that `verify` can check data of another version).
    pub engine_version: String,
    designs: u64,
    rows_per_material: u64,
    chunk_rows: u64,
    batches_per_chunk: u64,
    batches_per_material: u64,
}

impl Plan {
    /// Builds the plan; `confirmed` is `--yes` (for sweeps over 10^10 rows).
    pub fn new(spec: Spec, params: Params, confirmed: bool) -> Result<Self> {
        spec.check_size(confirmed)?;
        let bounds = spec.resolve_bounds(&params.bounds);
        bounds.validate(&spec.path.display().to_string())?;
        let sampler = match spec.sampler {
            SamplerSpec::Grid { levels } => Sampler::Grid(Grid::new(levels, &bounds)),
            SamplerSpec::Lhs { samples } => {
                Sampler::Lhs(Box::new(Lhs::new(samples, spec.seed, &bounds)))
            }
            SamplerSpec::Sobol { samples } => {
                Sampler::Sobol(Box::new(Sobol::new(samples, spec.seed, &bounds)))
            }
            SamplerSpec::Table { ref table } => {
                if !spec.allow_out_of_bounds {
                    table.check_bounds(&bounds)?;
                }
                Sampler::Table(table.clone())
            }
        };
        let designs = sampler.len();
        let rows_per_material = designs
            .checked_mul(spec.placements.len() as u64)
            .ok_or_else(|| Error::Input("the sweep is too large to index".into()))?;
        let chunk_rows = spec.output.chunk_rows.min(rows_per_material).max(1);
        let batch_rows = BATCH_ROWS.min(chunk_rows);
        let batches_per_chunk = chunk_rows.div_ceil(batch_rows);
        let full_chunks = rows_per_material / chunk_rows;
        let tail = rows_per_material % chunk_rows;
        let batches_per_material = full_chunks * batches_per_chunk + tail.div_ceil(batch_rows);
        let chunks = rows_per_material.div_ceil(chunk_rows) * spec.materials.len() as u64;
        if chunks > 10_000_000 {
            return Err(Error::File {
                path: spec.path.clone(),
                message: format!(
                    "output.chunk_rows = {} would write {chunks} files; raise it",
                    spec.output.chunk_rows
                ),
            });
        }
        let sim = SimOptions::with_dt(spec.dt_s);
        sim.check(&params, &spec.dt_field())?;
        Ok(Plan {
            spec,
            params,
            bounds,
            sampler,
            sim,
            engine_version: env!("CARGO_PKG_VERSION").to_string(),
            designs,
            rows_per_material,
            chunk_rows,
            batches_per_chunk,
            batches_per_material,
        })
    }

    /// Design points per material and placement.
    pub fn designs(&self) -> u64 {
        self.designs
    }

    /// Rows per material (designs x placements).
    pub fn rows_per_material(&self) -> u64 {
        self.rows_per_material
    }

    /// Rows of the whole sweep.
    pub fn rows(&self) -> u64 {
        self.rows_per_material * self.spec.materials.len() as u64
    }

    /// Rows per batch.
    pub fn batch_rows(&self) -> u64 {
        BATCH_ROWS.min(self.chunk_rows)
    }

    /// Chunks per material.
    pub fn chunks_per_material(&self) -> u64 {
        self.rows_per_material.div_ceil(self.chunk_rows)
    }

    /// Chunks of the whole sweep.
    pub fn chunks(&self) -> u64 {
        self.chunks_per_material() * self.spec.materials.len() as u64
    }

    /// Batches of the whole sweep.
    pub fn batches(&self) -> u64 {
        self.batches_per_material * self.spec.materials.len() as u64
    }

    /// Chunk `id < chunks()`.
    pub fn chunk(&self, id: u64) -> Chunk {
        let per = self.chunks_per_material();
        let (m, part) = (id / per, id % per);
        let start = part * self.chunk_rows;
        let end = (start + self.chunk_rows).min(self.rows_per_material);
        let base = m * self.rows_per_material;
        Chunk {
            id,
            material: self.spec.materials[m as usize],
            part,
            rows: start..end,
            index: base + start..base + end,
        }
    }

    /// Batch `id < batches()`.
    pub fn batch(&self, id: u64) -> Batch {
        let (m, lb) = (
            id / self.batches_per_material,
            id % self.batches_per_material,
        );
        let (part, k) = (lb / self.batches_per_chunk, lb % self.batches_per_chunk);
        let chunk_start = part * self.chunk_rows;
        let chunk_end = (chunk_start + self.chunk_rows).min(self.rows_per_material);
        let start = chunk_start + k * self.batch_rows();
        let end = (start + self.batch_rows()).min(chunk_end);
        Batch {
            id,
            chunk: m * self.chunks_per_material() + part,
            material: self.spec.materials[m as usize],
            rows: start..end,
            last_in_chunk: end == chunk_end,
        }
    }

    /// Batches of chunk `chunk`.
    pub fn batches_in_chunk(&self, chunk: u64) -> u64 {
        let c = self.chunk(chunk);
        (c.rows.end - c.rows.start).div_ceil(self.batch_rows())
    }

    /// Batch `k` of chunk `chunk` (the same batch as [`Plan::batch`] gives for its global id).
    pub fn chunk_batch(&self, chunk: u64, k: u64) -> Batch {
        let per = self.chunks_per_material();
        let (m, part) = (chunk / per, chunk % per);
        self.batch(m * self.batches_per_material + part * self.batches_per_chunk + k)
    }

    /// Whether the rows of infeasible designs are left unwritten, so that designs known to
    /// be infeasible before their run are screened out and not integrated.
    pub fn screens(&self) -> bool {
        self.spec.output.screen && matches!(self.spec.output.keep, Keep::Feasible | Keep::Top(_))
    }

    /// Whether a worker takes the same batch of every material's chunk of one part at once,
    /// sampling its design points once for all of them. So it does when the sweep screens
    /// (sampling then costs more than the few runs); with `keep = "all"` every row is
    /// integrated and written, and one chunk at a time keeps one row group in memory.
    pub fn shares_points(&self) -> bool {
        self.screens() && self.spec.materials.len() > 1
    }

    /// The most chunks a task holds, and so the files the writer keeps open at once: one per
    /// material when the points are shared, else one.
    pub fn task_chunks(&self) -> usize {
        if self.shares_points() {
            self.spec.materials.len()
        } else {
            1
        }
    }

    /// Design points per block (see the module docs).
    pub fn block_points(&self) -> u64 {
        (BATCH_ROWS / self.spec.placements.len() as u64).max(1)
    }

    /// Whether `rows` (of a material's index space) are one whole block: its `q` points in
    /// order with the first placement, then with the next, so that row `k q + i` is point `i`
    /// of the block with placement `k`.
    pub fn whole_block(&self, rows: &Span<u64>) -> bool {
        let (q, p) = (self.block_points(), self.spec.placements.len() as u64);
        let first = rows.start / (q * p) * q;
        rows.start.is_multiple_of(q * p)
            && first < self.designs
            && rows.end - rows.start == q.min(self.designs - first) * p
    }

    /// Design point and placement index (into the spec's placements) of row `r` of a
    /// material's index space.
    #[inline]
    pub fn row_index(&self, r: u64) -> (u64, usize) {
        let p = self.spec.placements.len() as u64;
        let q = self.block_points();
        let (block, o) = (r / (q * p), r % (q * p));
        let first = block * q;
        let qk = q.min(self.designs - first);
        (first + o % qk, (o / qk) as usize)
    }

    /// [`Plan::row_index`] of every row of `rows`, in order, computed incrementally (no
    /// division per row).
    pub fn row_indices(&self, rows: std::ops::Range<u64>) -> impl Iterator<Item = (u64, usize)> {
        let p = self.spec.placements.len() as u64;
        let q = self.block_points();
        let designs = self.designs;
        let start = rows.start;
        let (mut block, mut o) = (start / (q * p), start % (q * p));
        let mut qk = q.min(designs - (block * q).min(designs)).max(1);
        // `i` is `o % qk`, counted.
        let (mut j, mut k, mut i) = (block * q + o % qk, o / qk, o % qk);
        rows.map(move |_| {
            let here = (j, k as usize);
            (o, i) = (o + 1, i + 1);
            if o == q * p {
                (block, o) = (block + 1, 0);
                qk = q.min(designs - (block * q).min(designs)).max(1);
                (j, k, i) = (block * q, 0, 0);
            } else if i == qk {
                (j, k, i) = (block * q, k + 1, 0);
            } else {
                j += 1;
            }
            here
        })
    }

    /// Design point and placement of row `r` of a material's index space.
    #[inline]
    pub fn row(&self, r: u64) -> (u64, Placement) {
        let (j, p) = self.row_index(r);
        (j, self.spec.placements[p])
    }

    /// What identifies this sweep's data.
    pub fn identity(&self) -> Identity {
        Identity {
            spec: self.spec.to_toml(&self.params.bounds),
            model: self.params.to_toml(),
            version: self.engine_version.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn plan(text: &str) -> Plan {
        let spec = Spec::from_toml(Path::new("p.toml"), text).unwrap();
        Plan::new(spec, Params::default(), false).unwrap()
    }

    #[test]
    fn batches_tile_every_chunk_and_chunks_tile_every_material() {
        let p = plan(
            "sampler = \"lhs\"\nsamples = 10000\nmaterials = [\"pvc\", \"copper\"]\n\
             [output]\nchunk_rows = 9000\n",
        );
        assert_eq!(p.rows_per_material(), 20_000);
        assert_eq!(p.chunks(), 6);
        let mut next = [0u64; 6];
        let mut last_seen = [false; 6];
        for b in 0..p.batches() {
            let batch = p.batch(b);
            let chunk = p.chunk(batch.chunk);
            assert_eq!(batch.material, chunk.material);
            let c = batch.chunk as usize;
            let expect = if next[c] == 0 {
                chunk.rows.start
            } else {
                next[c]
            };
            assert_eq!(batch.rows.start, expect, "batch {b}");
            assert!(batch.rows.end <= chunk.rows.end);
            next[c] = batch.rows.end;
            assert_eq!(batch.last_in_chunk, batch.rows.end == chunk.rows.end);
            last_seen[c] |= batch.last_in_chunk;
        }
        for c in 0..6 {
            assert_eq!(next[c], p.chunk(c as u64).rows.end);
            assert!(last_seen[c]);
        }
        let mut b = 0;
        for c in 0..p.chunks() {
            for k in 0..p.batches_in_chunk(c) {
                assert_eq!(p.chunk_batch(c, k), p.batch(b));
                b += 1;
            }
        }
        assert_eq!(b, p.batches());
        assert_eq!(p.chunk(5).index, 38_000..40_000);
        assert_eq!(p.chunk(3).material, Material::Copper);
    }

    #[test]
    fn rows_come_in_blocks_of_design_points_one_placement_after_the_other() {
        let p = plan("sampler = \"lhs\"\nsamples = 5000\n");
        assert_eq!(p.block_points(), 4096);
        assert_eq!(p.row(0), (0, Placement::Behind));
        assert_eq!(p.row(4095), (4095, Placement::Behind));
        assert_eq!(p.row(4096), (0, Placement::Underneath));
        assert_eq!(p.row(8191), (4095, Placement::Underneath));
        // the last block has 904 points
        assert_eq!(p.row(8192), (4096, Placement::Behind));
        assert_eq!(p.row(8192 + 904), (4096, Placement::Underneath));
        assert_eq!(p.row(9999), (4999, Placement::Underneath));
        // every (point, placement) exactly once
        let mut seen = vec![[false; 2]; 5000];
        for r in 0..p.rows_per_material() {
            let (j, k) = p.row_index(r);
            assert!(!std::mem::replace(&mut seen[j as usize][k], true));
        }
        let one = plan("sampler = \"lhs\"\nsamples = 9000\nplacements = [\"underneath\"]\n");
        assert_eq!(one.row(8999), (8999, Placement::Underneath));
    }

    #[test]
    fn row_indices_walk_the_rows_exactly_as_row_index_says() {
        for (samples, placements, chunk) in [
            (20_000u64, "[\"behind\", \"underneath\"]", 15_000u64),
            (5_000, "[\"underneath\"]", 3_000),
            (4_097, "[\"behind\", \"underneath\"]", 8_192),
        ] {
            let spec = Spec::from_toml(
                std::path::Path::new("s.toml"),
                &format!(
                    "sampler = \"lhs\"\nsamples = {samples}\nplacements = {placements}\n\
                     [output]\nchunk_rows = {chunk}\n"
                ),
            )
            .unwrap();
            let plan = Plan::new(spec, Params::default(), false).unwrap();
            let rows = samples * plan.spec.placements.len() as u64;
            for range in [0..rows, 1..rows, 4095..9000.min(rows), rows - 3..rows] {
                let want: Vec<_> = range.clone().map(|r| plan.row_index(r)).collect();
                let got: Vec<_> = plan.row_indices(range).collect();
                assert_eq!(got, want);
            }
        }
    }

    #[test]
    fn a_whole_block_holds_its_points_in_order_with_each_placement_in_turn() {
        for text in [
            "sampler = \"lhs\"\nsamples = 10000\n[output]\nchunk_rows = 8192\n",
            "sampler = \"lhs\"\nsamples = 10000\n[output]\nchunk_rows = 9000\n",
            "sampler = \"lhs\"\nsamples = 10000\nplacements = [\"behind\"]\n",
        ] {
            let p = plan(text);
            let np = p.spec.placements.len() as u64;
            let mut whole = 0;
            for b in 0..p.batches() {
                let rows = p.batch(b).rows;
                let is_whole = p.whole_block(&rows);
                let n = (rows.end - rows.start) / np;
                let (first, _) = p.row_index(rows.start);
                let laid_out = (rows.end - rows.start).is_multiple_of(np)
                    && (0..rows.end - rows.start)
                        .all(|i| p.row_index(rows.start + i) == (first + i % n, (i / n) as usize));
                if is_whole {
                    whole += 1;
                    assert!(
                        laid_out && rows.start.is_multiple_of(p.block_points() * np),
                        "{text} {b}"
                    );
                }
            }
            // Chunks of whole blocks give whole blocks only; the others some.
            assert!(whole > 0, "{text}");
        }
        let p = plan("sampler = \"lhs\"\nsamples = 10000\n[output]\nchunk_rows = 8192\n");
        assert!((0..p.batches()).all(|b| p.whole_block(&p.batch(b).rows)));
    }
}
