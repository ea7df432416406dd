//! Model selection cost: `HomotopicModel::fit` with `n_components = "auto"` (5-fold
//! cross-validation over N_C = 1..4 and six ridges per class, then the final EM fit) against
//! the paper's fixed N_C = 3, on the synthetic ATC training data (1300 tracks, 13 classes,
//! T = 100), on one core (a one-thread rayon pool), and on the real ATC training split when
//! the shared data folder is there.
//!
//! `cargo bench --bench selection`

#[path = "common/atc_env.rs"]
mod atc_env;

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use hig_env::belief::{HomotopicModel, ModelConfig};
use hig_env::data::{load_dataset, LoadRequest};
use hig_env::Scene;

fn bench(c: &mut Criterion) {
    let sc = Scene::builtin("atc").expect("atc scene");
    let (train, _) = load_dataset(&sc, &LoadRequest::for_scene(&sc)).expect("synthetic ATC");
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("pool");
    let mut cases = vec![("synthetic", train)];
    let (real, _, is_real) = atc_env::datasets("atc");
    if is_real {
        cases.push(("real", real));
    }
    let mut g = c.benchmark_group("model_fit_1core");
    g.sample_size(10);
    for (kind, ds) in &cases {
        let auto = one.install(|| HomotopicModel::fit(ds, &ModelConfig::default()).expect("fit"));
        let chosen: Vec<usize> = auto.selection().map(|s| s.n_components).collect();
        eprintln!(
            "atc {kind}: {} tracks, {} classes, chosen N_C {chosen:?}",
            ds.len(),
            ds.classes.len()
        );
        g.bench_function(format!("atc_{kind}_auto"), |b| {
            b.iter(|| one.install(|| black_box(HomotopicModel::fit(ds, &ModelConfig::default()).expect("fit"))))
        });
        g.bench_function(format!("atc_{kind}_fixed3"), |b| {
            b.iter(|| one.install(|| black_box(HomotopicModel::fit(ds, &ModelConfig::fixed(3)).expect("fit"))))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
