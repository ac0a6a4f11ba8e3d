//! The demo end to end (deliverable: ≤ 60 s on the 2-core machine): the
//! paper's campaign synthesised (315 frames rendered), loaded, measured,
//! fused, identified and reported — what `straightedge demo` does, in a
//! fresh folder each time.

use criterion::{Criterion, SamplingMode, criterion_group, criterion_main};
use straightedge::campaign;
use straightedge::design::paper_design;
use straightedge::pipeline::{RunOptions, run};
use straightedge::synth::campaign::{SynthOptions, synthesize};

fn demo() {
    let dir = tempfile::tempdir().unwrap();
    synthesize(
        &dir.path().join("campaign"),
        &paper_design(),
        &SynthOptions::default(),
    )
    .unwrap();
    let c = campaign::load(&dir.path().join("campaign/manifest.toml")).unwrap();
    let out = dir.path().join("results");
    run(&c, &out, &RunOptions::default()).unwrap();
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("campaign");
    group.sampling_mode(SamplingMode::Flat);
    group.sample_size(10);
    group.measurement_time(std::time::Duration::from_secs(60));
    group.bench_function("demo_paper_end_to_end", |b| b.iter(demo));
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
