//! Sweep throughput in rows per second: the whole `trainsweep sweep` path (sampler, kernel,
//! Arrow columns, Parquet writer, files on disk), and its stages on their own.
//!
//! ```text
//! cargo bench --bench sweep                 # everything
//! cargo bench --bench sweep -- end_to_end   # one group
//! ```

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use parquet::arrow::arrow_writer::ArrowWriterOptions;
use parquet::arrow::ArrowWriter;
use parquet::file::properties::WriterProperties;
use rayon::prelude::*;
use trainsweep::sweep::{self, Compression, Plan, RunOptions, Spec};
use trainsweep::{evaluate_many, store, Design, Evaluation, Params};

fn plan(samples: u64, dir: &Path) -> Plan {
    let text = format!(
        "name = \"bench\"\nsampler = \"lhs\"\nsamples = {samples}\nseed = 1\n\
         [output]\ndir = {:?}\n",
        dir.display().to_string()
    );
    let spec = Spec::from_toml(Path::new("bench.toml"), &text).unwrap();
    Plan::new(spec, Params::default(), true).unwrap()
}

/// One batch of evaluated rows, as the workers build them.
fn evaluated(plan: &Plan, rows: std::ops::Range<u64>) -> (Vec<Evaluation>, Vec<u64>) {
    let designs: Vec<Design> = rows
        .clone()
        .map(|r| {
            let (j, p) = plan.row(r);
            Design::from_array(plan.sampler.point(j), plan.spec.materials[0], p)
        })
        .collect();
    let filler = trainsweep::evaluate(&plan.params, &Design::TABLE4, &plan.sim);
    let mut out = vec![filler; designs.len()];
    evaluate_many(&plan.params, &designs, &plan.sim, &mut out);
    let ids = rows.map(|r| plan.row(r).0).collect();
    (out, ids)
}

fn end_to_end(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let mut g = c.benchmark_group("end_to_end");
    g.sample_size(10);
    // 2^17 designs x 7 materials x 2 placements = 1,835,008 rows per iteration, every core
    for label in ["keep_all", "keep_feasible"] {
        let dir = tmp.path().join(label);
        let mut p = plan(1 << 17, &dir);
        if label == "keep_feasible" {
            p.spec.output.keep = sweep::Keep::Feasible;
        }
        g.throughput(Throughput::Elements(p.rows()));
        g.bench_function(label, |b| {
            // A finished chunk is never rewritten, so each run starts from an empty directory
            // (removed outside the timed part).
            b.iter_batched(
                || {
                    let _ = std::fs::remove_dir_all(&dir);
                },
                |()| sweep::run(&p, &RunOptions::default()).unwrap(),
                criterion::BatchSize::PerIteration,
            )
        });
    }
    g.finish();
}

fn stages(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let p = plan(1 << 16, tmp.path());
    let n = 8192u64;
    let mut g = c.benchmark_group("stages_one_thread");
    g.throughput(Throughput::Elements(n));
    g.bench_function("sampler", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for r in 0..n {
                acc += p.sampler.point(black_box(r / 2))[0];
            }
            acc
        })
    });
    let (evals, ids) = evaluated(&p, 0..n);
    let designs: Vec<Design> = evals.iter().map(|e| e.design).collect();
    let mut out = evals.clone();
    // per design evaluated; a sweep evaluates each design point once for both placements
    g.bench_function("kernel_evaluate_many", |b| {
        b.iter(|| evaluate_many(&p.params, black_box(&designs), &p.sim, &mut out))
    });
    g.bench_function("arrow_columns", |b| {
        b.iter(|| store::record_batch(black_box(&evals), &ids))
    });
    g.finish();
}

/// The Parquet encoder on one thread (`ArrowWriter` into memory) with the dataset's writer
/// properties, at the default zstd level -1, at level 1, and uncompressed. The sweep runs the
/// same encoding spread over its encoder threads; this is its cost per row.
fn writer(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let p = plan(1 << 16, tmp.path());
    let n = 1u64 << 17;
    let batches: Vec<_> = (0..n / 8192)
        .map(|k| {
            let (e, ids) = evaluated(&p, k * 8192..(k + 1) * 8192);
            store::record_batch(&e, &ids)
        })
        .collect();
    let encode = |props: &WriterProperties, out: &mut Vec<u8>| {
        let mut w = ArrowWriter::try_new_with_options(
            out,
            store::schema(),
            ArrowWriterOptions::new()
                .with_properties(props.clone())
                .with_skip_arrow_metadata(true),
        )
        .unwrap();
        for b in &batches {
            w.write(b).unwrap();
        }
        w.close().unwrap();
    };
    let mut g = c.benchmark_group("parquet_writer_one_thread");
    g.sample_size(10);
    g.throughput(Throughput::Elements(n));
    for (label, compression) in [
        ("zstd_-1_default", Compression::Zstd(-1)),
        ("zstd_1", Compression::Zstd(1)),
        ("uncompressed", Compression::None),
    ] {
        let config = store::WriterConfig {
            compression,
            row_group_rows: trainsweep::sweep::DEFAULT_ROW_GROUP_ROWS,
        };
        let props = store::properties(&config, vec![]).unwrap();
        let mut buf = Vec::new();
        encode(&props, &mut buf);
        eprintln!("{label}: {:.1} bytes per row", buf.len() as f64 / n as f64);
        g.bench_function(label, |b| {
            b.iter_batched(
                || Vec::with_capacity(buf.len() + (1 << 20)),
                |mut out: Vec<u8>| {
                    encode(&props, &mut out);
                    out.len()
                },
                BatchSize::LargeInput,
            )
        });
    }
    g.finish();
}

/// Every row of the 2^17-point sweep (7 materials x 2 placements, 1,835,008 designs) on two
/// threads: the kernel alone (`evaluate_many` in slices of 256, what `evaluate` runs), and
/// `pipeline::evaluate_rows`, which `trainsweep.evaluate` in Python calls (one run per design
/// point for both placements, then the record batches). `python/bench/evaluate_throughput.py`
/// times the same rows from Python and as a sweep.
fn two_threads(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let p = plan(1 << 17, tmp.path());
    let mut designs = Vec::new();
    for &m in &p.spec.materials {
        for &placement in &p.spec.placements {
            for j in 0..p.spec.designs() {
                designs.push(Design::from_array(p.sampler.point(j), m, placement));
            }
        }
    }
    let pool = trainsweep::pipeline::thread_pool(Some(2)).unwrap();
    let filler = trainsweep::evaluate(&p.params, &Design::TABLE4, &p.sim);
    let mut out = vec![filler; designs.len()];
    let mut g = c.benchmark_group("two_threads");
    g.sample_size(10);
    g.throughput(Throughput::Elements(designs.len() as u64));
    g.bench_function("evaluate_many", |b| {
        b.iter(|| {
            pool.install(|| {
                designs
                    .par_chunks(256)
                    .zip(out.par_chunks_mut(256))
                    .for_each(|(d, o)| evaluate_many(&p.params, d, &p.sim, o))
            })
        })
    });
    g.bench_function("evaluate_rows", |b| {
        b.iter(|| {
            pool.install(|| trainsweep::pipeline::evaluate_rows(&p.params, &designs, &p.sim, None))
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, stages, writer, end_to_end, two_threads);
criterion_main!(benches);
