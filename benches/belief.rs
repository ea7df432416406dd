//! Belief update and marginal cost: 39 components (13 classes x 3), T = 100, 10 prior detections.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use hig_env::belief::Belief;

fn prepared() -> Belief {
    let model = Arc::new(common::synthetic_model(13, 3, 100, 42));
    let mut b = Belief::new(Arc::clone(&model));
    let m0 = model.components()[0].mean.clone();
    for t in (0..50).step_by(5) {
        let z = [m0[2 * t] + 0.2, m0[2 * t + 1] - 0.1];
        b.update([z[0] + 1.0, z[1] + 1.0], t, Some(z)).unwrap();
    }
    b
}

fn bench(c: &mut Criterion) {
    let base = prepared();
    // The steady state of in-place updates (amortised growth): room for the next detection.
    let fresh = || {
        let mut b = base.clone();
        b.reserve(1);
        b
    };
    let m0 = base.model().components()[0].mean.clone();
    let z = [m0[100] + 0.1, m0[101] + 0.1];
    c.bench_function("belief_update_detection_39c_T100_after10", |bch| {
        bch.iter_batched(
            fresh,
            |mut b| {
                black_box(b.update([z[0] + 1.5, z[1]], 50, Some(z)).unwrap());
                b
            },
            BatchSize::SmallInput,
        )
    });
    // The same on a belief whose buffers are exactly full (every factor reallocates).
    c.bench_function("belief_update_detection_39c_T100_after10_realloc", |bch| {
        bch.iter_batched(
            || base.clone(),
            |mut b| {
                black_box(b.update([z[0] + 1.5, z[1]], 50, Some(z)).unwrap());
                b
            },
            BatchSize::SmallInput,
        )
    });
    c.bench_function("belief_update_miss_39c_T100_after10", |bch| {
        bch.iter_batched(
            fresh,
            |mut b| {
                black_box(b.update([z[0] + 1.5, z[1]], 50, None).unwrap());
                b
            },
            BatchSize::SmallInput,
        )
    });
    c.bench_function("belief_all_marginals_39c_T100_after10", |bch| {
        bch.iter_batched(
            || base.clone(),
            |b| {
                b.prepare_marginals();
                black_box(b.marginal(38, 99).unwrap());
                b
            },
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
