//! Level-loading benchmark: each shipped level's script run and its scene built (`script::load_file`),
//! the time a designer waits for a hot reload. The script part runs under the sandbox's clock limit
//! (2 s by default, which the tests check as behaviour); how fast a level loads is measured here.
//!
//! `cargo bench -p engine --bench load`.

use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let levels = Path::new(env!("CARGO_MANIFEST_DIR")).join("../levels");
    let mut group = c.benchmark_group("load_level");
    group.sample_size(10);
    for file in ["seed_demo.rhai", "colonnade.rhai", "city_block.rhai"] {
        let path = levels.join(file);
        group.bench_function(file, |b| {
            b.iter(|| engine::script::load_file(&path).expect("level loads"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
