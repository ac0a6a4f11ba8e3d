//! Jacobian build + identification for 100 … 100 000 poses × 24 parameters
//! (the KR-15/2 with the paper's assigned errors, EE point 0.2 m along z6).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use straightedge::identify::{
    ColumnScaling, IterateOptions, PointMeasurement, PointProblem, RankRule, iterate, solve,
};
use straightedge::synth::paper;

/// `count` poses: the paper's home plus multiples of its increments, wrapped
/// so that long runs keep visiting new configurations.
fn measurements(count: usize) -> Vec<PointMeasurement> {
    let (_, _, actual) = paper::setup().unwrap();
    let deg = std::f64::consts::PI / 180.0;
    let poses: Vec<Vec<f64>> = (0..count)
        .map(|k| {
            (0..6)
                .map(|j| {
                    let step = paper::INCREMENT_DEG[j] * (1.0 + 0.013 * j as f64);
                    (paper::HOME_DEG[j] + k as f64 * step) * deg
                })
                .collect()
        })
        .collect();
    paper::measure(&actual, &poses, None).unwrap()
}

fn bench(c: &mut Criterion) {
    let (nominal, set, _) = paper::setup().unwrap();
    let zero = vec![0.0; set.len()];
    let mut group = c.benchmark_group("jacobian_and_identification");
    group.sample_size(20);
    for count in [100usize, 1_000, 10_000, 100_000] {
        let meas = measurements(count);
        let prob = PointProblem::tool_point(&nominal, &set, &meas, 1.0);
        group.bench_with_input(BenchmarkId::new("one_step", count), &count, |b, _| {
            b.iter(|| {
                let f = prob.factor(black_box(&zero)).unwrap();
                solve(&f, &RankRule::Relative(1e-6), &ColumnScaling::None).unwrap()
            })
        });
        if count == 100_000 {
            // The same on one thread, for the parallel speed-up in one run.
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            group.bench_with_input(
                BenchmarkId::new("one_step_1_thread", count),
                &count,
                |b, _| {
                    b.iter(|| {
                        pool.install(|| {
                            let f = prob.factor(black_box(&zero)).unwrap();
                            solve(&f, &RankRule::Relative(1e-6), &ColumnScaling::None).unwrap()
                        })
                    })
                },
            );
        }
        if count == 100 || count == 100_000 {
            let opts = IterateOptions::default();
            group.bench_with_input(BenchmarkId::new("iterate", count), &count, |b, _| {
                b.iter(|| iterate(black_box(&zero), |d| prob.factor(d), &opts).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
