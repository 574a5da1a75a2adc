//! Kernel throughput: designs evaluated per second, single-threaded, at the default step.
//!
//! The designs are the step study's: the 64 corners and 1000 Halton points of the Table 2 box,
//! each with all seven materials (7 448 designs), so the mix of no-starts, stalls and full runs
//! is the box's own. `cargo bench --bench kernel`; criterion reports elements/s = evaluations/s.
//!
//! `kernel_lhs` runs the sweep's own designs instead: the first 1 024 points of the main job's
//! Latin hypercube (`sweeps/default.toml`: 2 000 000 samples, seed 2450, the whole box), each
//! material in turn, as a sweep worker evaluates one material's batch. `kernel_lhs_dt` runs
//! them at three steps, to split the time into a cost per RK4 step and a cost per design.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;
use trainsweep::model::{Design, Material, Placement};
use trainsweep::sample::Lhs;
use trainsweep::sim::study::box_designs;
use trainsweep::{evaluate, evaluate_many, evaluate_many_with, KernelPath, Params, SimOptions};

fn kernel(c: &mut Criterion) {
    let p = Params::default();
    let designs = box_designs(&p, 1000);
    let opts = SimOptions::default();
    let mut group = c.benchmark_group("kernel");
    group.throughput(Throughput::Elements(designs.len() as u64));
    group.sample_size(20);
    group.bench_function("scalar_evaluate", |b| {
        b.iter(|| {
            let mut feasible = 0usize;
            for d in &designs {
                feasible += evaluate(&p, black_box(d), &opts).feasible() as usize;
            }
            feasible
        })
    });
    // One output buffer, reused, as a sweep worker reuses its own.
    let mut out = vec![evaluate(&p, &designs[0], &opts); designs.len()];
    group.bench_function("evaluate_many", |b| {
        b.iter(|| evaluate_many(&p, black_box(&designs), &opts, &mut out))
    });
    // Every path this CPU can run (evaluate_many above is the widest of them).
    for path in KernelPath::available() {
        group.bench_function(format!("evaluate_many_{path}"), |b| {
            b.iter(|| evaluate_many_with(path, &p, black_box(&designs), &opts, &mut out))
        });
    }
    group.finish();
}

fn kernel_lhs(c: &mut Criterion) {
    let p = Params::default();
    let lhs = Lhs::new(2_000_000, 2450, &p.bounds);
    let designs: Vec<Design> = Material::ALL
        .into_iter()
        .flat_map(|m| (0..1024).map(move |j| (m, j)))
        .map(|(m, j)| Design::from_array(lhs.point(j), m, Placement::Behind))
        .collect();
    let opts = SimOptions::default();
    let mut out = vec![evaluate(&p, &designs[0], &opts); designs.len()];
    let mut group = c.benchmark_group("kernel_lhs");
    group.throughput(Throughput::Elements(designs.len() as u64));
    group.sample_size(20);
    group.bench_function("evaluate_many", |b| {
        b.iter(|| evaluate_many(&p, black_box(&designs), &opts, &mut out))
    });
    group.finish();
    let steps: f64 = out.iter().map(|e| f64::from(e.outcome.steps)).sum();
    eprintln!(
        "kernel_lhs: {} designs, {:.1} RK4 steps each on average",
        designs.len(),
        steps / designs.len() as f64
    );

    // The same designs at the default step, half and a quarter of it: the time per design
    // grows with the steps taken, and the line through the three points splits it into a
    // cost per RK4 step (the slope) and a cost paid once per design (the intercept: the
    // train's constants, the cut at L_a, the coast, the constraints, the lane changes).
    let mut group = c.benchmark_group("kernel_lhs_dt");
    group.throughput(Throughput::Elements(designs.len() as u64));
    group.sample_size(20);
    for dt in [0.006, 0.003, 0.0015] {
        let opts = SimOptions::with_dt(dt);
        group.bench_function(format!("{dt}"), |b| {
            b.iter(|| evaluate_many(&p, black_box(&designs), &opts, &mut out))
        });
        // Once more, untimed: a filter may have skipped the benchmark above.
        evaluate_many(&p, &designs, &opts, &mut out);
        let steps: f64 = out.iter().map(|e| f64::from(e.outcome.steps)).sum();
        eprintln!(
            "kernel_lhs_dt/{dt}: {:.1} RK4 steps per design on average",
            steps / designs.len() as f64
        );
    }
    group.finish();
}

criterion_group!(benches, kernel, kernel_lhs);
criterion_main!(benches);
