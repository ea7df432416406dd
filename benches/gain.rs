//! One full ATC heatcube (HIG and MIG): 96 cells x 99 times (t = 1 .. 99) x 39 components, on
//! the belief after the initial detection at t = 0, and the same later in an episode.
//!
//! The model is fitted (N_C = 3) on the real ATC training split when the shared data is present,
//! else it is the synthetic stand-in of `tests/common/atc.rs`; the bench prints which.

#[path = "../tests/common/mod.rs"]
mod common;

use common::atc;

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use hig_env::belief::Belief;
use hig_env::gain::fast::for_belief;
use hig_env::gain::GainKind;

fn bench(c: &mut Criterion) {
    let (model, tests, real) = atc::atc_model_and_tests();
    eprintln!(
        "heatcube bench on the {} ATC model ({} components)",
        if real { "real-data" } else { "synthetic stand-in" },
        model.n_components()
    );
    let y = &tests[0];
    let mut b0 = Belief::new(Arc::clone(&model));
    b0.update([y[0][0] + 0.01, y[0][1] + 0.01], 0, Some(y[0])).unwrap();
    b0.prepare_marginals();
    let mut b3 = b0.clone();
    for t in [20, 40] {
        b3.update([y[t][0] + 1.0, y[t][1]], t, Some(y[t])).unwrap();
    }
    b3.prepare_marginals();
    for (name, kind) in [("hig", GainKind::Homotopic), ("mig", GainKind::Metric)] {
        let cube = for_belief(&b0, kind, 0);
        eprintln!("{name}: {} times x {} cells", cube.n_times, cube.cells.len());
        c.bench_function(&format!("heatcube_atc_{name}_t0_99x96x39"), |bch| {
            bch.iter(|| black_box(for_belief(black_box(&b0), kind, 0)))
        });
        c.bench_function(&format!("heatcube_atc_{name}_t40_59x96x39"), |bch| {
            bch.iter(|| black_box(for_belief(black_box(&b3), kind, 40)))
        });
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = bench
}
criterion_main!(benches);
