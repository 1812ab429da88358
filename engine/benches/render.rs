//! Frame-time benchmark of every method on the seed demo scene at 1280x720, on 1 and 2 threads.
//!
//! `cargo bench -p engine --bench render`. Criterion reports the time per frame; the SDF evaluations per
//! pixel of each method are printed once before measuring.

use criterion::{criterion_group, criterion_main, Criterion};
use engine::{render, Frame, Method, RenderSettings};
use std::path::Path;

fn bench(c: &mut Criterion) {
    let level = Path::new(env!("CARGO_MANIFEST_DIR")).join("../levels/seed_demo.rhai");
    let scene = engine::script::load_file(&level).expect("seed demo loads");
    let mut group = c.benchmark_group("seed_demo_1280x720");
    group.sample_size(20);
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        for method in Method::ALL {
            let settings = RenderSettings {
                method,
                quality: scene.env.quality,
                ..RenderSettings::default()
            };
            let mut frame = Frame::image_only(1280, 720);
            let stats = pool
                .install(|| render(&scene, &scene.env.camera, &settings, &mut frame))
                .unwrap();
            if threads == 1 {
                println!(
                    "{method}: {:.3} SDF evaluations per pixel",
                    stats.evals_per_pixel()
                );
            }
            group.bench_function(format!("{method}/{threads}t"), |b| {
                b.iter(|| {
                    pool.install(|| render(&scene, &scene.env.camera, &settings, &mut frame))
                        .unwrap()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
