#!/usr/bin/env bash
# Same-run comparison with the seed article's own demo program (github.com/maximecb/batchmarching),
# on the seed demo scene at 1280x720: its four methods, one thread (it has no other), against ours
# at 1 and 2 threads.
#
# Both renderers run in one process, taking turns frame by frame: this machine's speed changes by
# up to 2x every second or so (a neighbour's load on the host), which separate processes taking
# turns only average out over many rounds. Each round times one frame of a demo method, then
# FRAMES frames of ours at 1 thread and at 2, each after 20 ms of untimed frames on the same pool.
# (Its threads idled through the demo's frame, and the first few frames after an idle spell run
# up to 2x slower here, which frames that follow each other, as in the game or `render
# --frames 20`, do not: `cone-lerp` at 2 threads took 3.65 ms per frame in rounds of 3 frames,
# 1.88 ms in rounds of 10, and 3.54 ms with a single untimed frame before 3.) A round's ratio is
# the demo's frame over the median of ours, and the table gives the median of the rounds' ratios
# (at 2 threads, and at 1) beside the median times.
#
# Usage: scripts/seed_demo_bench.sh DEMO_CHECKOUT [ROUNDS] [FRAMES]
#   DEMO_CHECKOUT: a clone of that repository (its src/render.rs and src/math.rs are used as they
#   are; only a read-only accessor for its evaluation counter is appended). Nothing of it is kept
#   here: it is built in a temporary crate, with this repository's engine, under the demo's own
#   release profile (opt-level 3, one codegen unit, LTO). The demo needs it (without it, 1.3–2x
#   slower); our engine was not measurably faster or slower under it than under the workspace's.
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)
demo=${1:?usage: scripts/seed_demo_bench.sh DEMO_CHECKOUT [ROUNDS] [FRAMES]}
rounds=${2:-8}
frames=${3:-3}
for f in render.rs math.rs; do
  [[ -f "$demo/src/$f" ]] || { echo "$demo/src/$f: not found (is it a clone of maximecb/batchmarching?)" >&2; exit 1; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/src"
cp "$demo/src/math.rs" "$demo/src/render.rs" "$work/src/"
echo 'pub fn eval_count() -> u64 { unsafe { EVAL_COUNT } }' >>"$work/src/render.rs"
# Our engine with the very dependency versions the workspace builds it with.
cp Cargo.lock "$work/"
cat >"$work/Cargo.toml" <<TOML
[package]
name = "seed-demo-bench"
version = "0.1.0"
edition = "2021"

[dependencies]
engine = { path = "$repo/engine" }
rayon = "1"

[profile.release]
opt-level = 3
codegen-units = 1
lto = true
TOML
cat >"$work/src/main.rs" <<'RS'
#![allow(dead_code, unused_variables, unused_parens, unused_mut, static_mut_refs)]
mod math;
mod render;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
}

/// Wall time of untimed frames before each pool's timed ones, in milliseconds.
const WARM_MS: f64 = 20.0;

// The demo renders the object unrotated (dt = 0), as the reference renders were made.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (level, rounds, frames): (&str, usize, usize) =
        (&args[1], args[2].parse().unwrap(), args[3].parse().unwrap());
    let scene = engine::script::load_file(std::path::Path::new(level)).expect("seed demo loads");
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .iter()
        .map(|&n| rayon::ThreadPoolBuilder::new().num_threads(n).build().unwrap())
        .collect();
    use engine::Method::*;
    use render::RenderMethod as D;
    let pairs = [
        ("standard", D::Standard, Sphere),
        ("accelerated", D::Accelerated, Relaxed),
        ("batch", D::Batch, Cone),
        ("approx", D::Approx, ConeLerp),
    ];
    let mut demo_fb = render::Image::new(1280, 720);
    let mut ours_fb = engine::Frame::image_only(1280, 720);
    let mut rows = Vec::new();
    for (dname, dm, om) in pairs {
        let settings = engine::RenderSettings { method: om, quality: scene.env.quality, ..Default::default() };
        let mut ours = |threads: usize| {
            let t0 = Instant::now();
            let stats = pools[threads - 1]
                .install(|| engine::render(&scene, &scene.env.camera, &settings, &mut ours_fb))
                .unwrap();
            (t0.elapsed().as_secs_f64() * 1000.0, stats.evals_per_pixel())
        };
        let (_, our_evals) = ours(1); // warm-up
        let (mut d_ms, mut o1, mut o2, mut ratio) = (vec![], vec![], vec![], vec![]);
        let mut demo_evals = 0.0;
        for _ in 0..rounds {
            let t0 = Instant::now();
            render::render_scene(&mut demo_fb, 200.0, 0.0, 0.0, 60.0, 0.0, dm);
            let d = t0.elapsed().as_secs_f64() * 1000.0;
            demo_evals = render::eval_count() as f64 / (1280.0 * 720.0);
            // Untimed frames first on each pool, for at least WARM_MS: its threads idled through
            // the demo's frame, and the first frames after that run slower, as no frame that
            // follows another does (in the game, or `render --frames`).
            let mut timed = |threads: usize| -> Vec<f64> {
                let warm = Instant::now();
                while warm.elapsed().as_secs_f64() * 1000.0 < WARM_MS {
                    ours(threads);
                }
                (0..frames).map(|_| ours(threads).0).collect()
            };
            let mut one = timed(1);
            let mut two = timed(2);
            ratio.push(d / median(&mut two));
            d_ms.push(d);
            o1.extend(one);
            o2.extend(two);
        }
        rows.push(format!(
            "| {dname} | {:.1} | {demo_evals:.2} | `{}` | {:.2} | {:.2} | {our_evals:.3} | {:.1}x | {:.1}x |",
            median(&mut d_ms), om.name(), median(&mut o1), median(&mut o2), median(&mut ratio),
            median(&mut d_ms.clone()) / median(&mut o1.clone()),
        ));
    }
    println!("| demo method | demo ms (1 thread) | evals/px | ours | ms, 1 thread | ms, 2 threads | evals/px | demo / ours, 2 threads | demo / ours, 1 thread |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for r in rows {
        println!("{r}");
    }
}
RS
echo "building the demo's renderer with our engine..." >&2
# (The demo's own code compiles with warnings; show the log only if it fails.)
if ! cargo build --release -q --manifest-path "$work/Cargo.toml" --target-dir target/seed-demo-bench 2>"$work/build.log"; then
  cat "$work/build.log" >&2
  exit 1
fi
# The demo prints two lines per frame; the table is what is ours.
target/seed-demo-bench/release/seed-demo-bench levels/seed_demo.rhai "$rounds" "$frames" | grep '^|'
