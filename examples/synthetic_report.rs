//! Generate the synthetic dataset of each built-in scene and print its counts, class sizes and
//! generation time: `cargo run --release --example synthetic_report [scene ...]`.

use std::collections::BTreeMap;
use std::time::Instant;

use hig_env::data::synthetic::{generate_with_progress, SyntheticConfig};
use hig_env::{Scene, Word};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let names: Vec<&str> = if args.is_empty() {
        hig_env::scene::BUILTIN_SCENES.to_vec()
    } else {
        args.iter().map(|s| s.as_str()).collect()
    };
    for name in names {
        let scene = Scene::builtin(name)?;
        let cfg = SyntheticConfig::for_scene(name)?;
        let t0 = Instant::now();
        let (tracks, stats) = generate_with_progress(&scene, &cfg, 0, &|_, _| {})?;
        let secs = t0.elapsed().as_secs_f64();
        let mut classes: BTreeMap<Word, usize> = BTreeMap::new();
        for t in &tracks {
            *classes.entry(scene.reduced_signature(&t.points)?).or_default() += 1;
        }
        let mut sizes: Vec<(usize, Word)> = classes.into_iter().map(|(w, n)| (n, w)).collect();
        sizes.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
        let non_empty: Vec<usize> = sizes.iter().filter(|(_, w)| !w.is_empty()).map(|s| s.0).collect();
        let at = |k: usize| non_empty.iter().filter(|&&n| n >= k).count();
        println!(
            "{name}: {} tracks in {secs:.2} s ({stats:?}); non-empty classes with >= 60: {}, >= 120: {}",
            tracks.len(),
            at(60),
            at(120)
        );
        let listing: Vec<String> = sizes.iter().take(20).map(|(n, w)| format!("{w} {n}")).collect();
        println!("  {}", listing.join(", "));
    }
    Ok(())
}
