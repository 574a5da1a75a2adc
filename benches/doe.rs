//! Design-of-experiments inputs: the samplers' points per second (Latin hypercube and Sobol),
//! and how fast a design table of 10^6 rows is read (CSV and Parquet).
//!
//! ```text
//! cargo bench --bench doe
//! cargo bench --bench doe -- table_reader
//! ```

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use trainsweep::sample::{DesignTable, Lhs, Sobol};
use trainsweep::{Bounds, Var};

fn samplers(c: &mut Criterion) {
    let b = Bounds::default();
    let n = 8192u64;
    let lhs = Lhs::new(1 << 20, 1, &b);
    let sobol = Sobol::new(1 << 20, 1, &b);
    let mut g = c.benchmark_group("samplers_one_thread");
    g.throughput(Throughput::Elements(n));
    // points of the middle of the 2^20 index space, as a sweep's batch would draw them
    let start = 1u64 << 19;
    g.bench_function("lhs", |bch| {
        bch.iter(|| {
            let mut acc = 0.0;
            for j in start..start + n {
                acc += lhs.point(black_box(j))[0];
            }
            acc
        })
    });
    g.bench_function("sobol", |bch| {
        bch.iter(|| {
            let mut acc = 0.0;
            for j in start..start + n {
                acc += sobol.point(black_box(j))[0];
            }
            acc
        })
    });
    g.finish();
}

const ROWS: u64 = 1_000_000;

/// 10^6 Sobol designs with a design_id, as CSV and as Parquet (float64 columns).
fn write_tables(dir: &Path) {
    let s = Sobol::new(ROWS, 3, &Bounds::default());
    let pts: Vec<[f64; 6]> = (0..ROWS).map(|j| s.point(j)).collect();
    let mut text = String::from("design_id");
    for v in Var::ALL {
        text.push(',');
        text.push_str(v.name());
    }
    text.push('\n');
    for (j, x) in pts.iter().enumerate() {
        text.push_str(&j.to_string());
        for v in x {
            text.push(',');
            text.push_str(&format!("{v:?}"));
        }
        text.push('\n');
    }
    std::fs::write(dir.join("designs.csv"), text).unwrap();
    let mut cols: Vec<(&str, ArrayRef)> = vec![(
        "design_id",
        Arc::new(Int64Array::from_iter_values(0..ROWS as i64)),
    )];
    for (v, var) in Var::ALL.into_iter().enumerate() {
        cols.push((
            var.name(),
            Arc::new(Float64Array::from_iter_values(pts.iter().map(|x| x[v]))),
        ));
    }
    let batch = RecordBatch::try_from_iter(cols).unwrap();
    let f = std::fs::File::create(dir.join("designs.parquet")).unwrap();
    let mut w = parquet::arrow::ArrowWriter::try_new(f, batch.schema(), None).unwrap();
    w.write(&batch).unwrap();
    w.close().unwrap();
}

fn table_reader(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    write_tables(tmp.path());
    let mut g = c.benchmark_group("table_reader");
    g.sample_size(10);
    g.throughput(Throughput::Elements(ROWS));
    for name in ["designs.csv", "designs.parquet"] {
        let path = tmp.path().join(name);
        g.bench_function(name, |b| {
            b.iter(|| {
                let t = DesignTable::load(black_box(&path)).unwrap();
                assert_eq!(t.len(), ROWS);
                t
            })
        });
    }
    g.finish();
}

criterion_group!(benches, samplers, table_reader);
criterion_main!(benches);
