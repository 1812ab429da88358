#!/usr/bin/env bash
# Same-run comparison with the seed article's own demo program (github.com/maximecb/batchmarching),
# on the seed demo scene at 1280x720: its four methods, one thread (it has no other), against ours
# at 1 and 2 threads, taking turns so both see the same moment of a shared, noisy machine.
#
# Usage: scripts/seed_demo_bench.sh DEMO_CHECKOUT [ROUNDS]
#   DEMO_CHECKOUT: a clone of that repository (its src/render.rs and src/math.rs are used as they
#   are; only a read-only accessor for its evaluation counter is appended). Nothing of it is kept
#   here: it is built in a temporary crate with the headless timing loop below instead of its
#   SDL window.
set -euo pipefail
cd "$(dirname "$0")/.."
demo=${1:?usage: scripts/seed_demo_bench.sh DEMO_CHECKOUT [ROUNDS]}
rounds=${2:-4}
for f in render.rs math.rs; do
  [[ -f "$demo/src/$f" ]] || { echo "$demo/src/$f: not found (is it a clone of maximecb/batchmarching?)" >&2; exit 1; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/src"
cp "$demo/src/math.rs" "$demo/src/render.rs" "$work/src/"
echo 'pub fn eval_count() -> u64 { unsafe { EVAL_COUNT } }' >>"$work/src/render.rs"
cat >"$work/Cargo.toml" <<'TOML'
[package]
name = "seed-demo-bench"
version = "0.1.0"
edition = "2021"

[profile.release]
opt-level = 3
codegen-units = 1
lto = true
TOML
cat >"$work/src/main.rs" <<'RS'
#![allow(dead_code, unused_variables, unused_parens, unused_mut)]
mod math;
mod render;
use render::{render_scene, Image, RenderMethod};

// Frames of one method at 1280x720, the object unrotated (dt = 0), as the reference renders were
// made: prints the frame times in ms and the evaluations per pixel as one JSON line.
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let method = match args[1].as_str() {
        "standard" => RenderMethod::Standard,
        "accelerated" => RenderMethod::Accelerated,
        "batch" => RenderMethod::Batch,
        _ => RenderMethod::Approx,
    };
    let frames: usize = args[2].parse().unwrap();
    let mut fb = Image::new(1280, 720);
    let mut ms = Vec::new();
    for _ in 0..frames {
        let t0 = std::time::Instant::now();
        render_scene(&mut fb, 200.0, 0.0, 0.0, 60.0, 0.0, method);
        ms.push(format!("{:.3}", t0.elapsed().as_secs_f64() * 1000.0));
    }
    let evals = render::eval_count() as f64 / (1280.0 * 720.0);
    println!("{{\"frame_ms\": [{}], \"sdf_evals_per_pixel\": {evals}}}", ms.join(", "));
}
RS
echo "building the demo's renderer and ours..." >&2
# (The demo's own code compiles with warnings; show the log only if it fails.)
if ! cargo build --release -q --manifest-path "$work/Cargo.toml" --target-dir "$work/target" 2>"$work/build.log"; then
  cat "$work/build.log" >&2
  exit 1
fi
cargo build --release -q -p game
python3 - "$work/target/release/seed-demo-bench" target/release/game "$rounds" <<'PY'
import json, statistics, subprocess, sys, tempfile
demo, ours, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
# (demo method, demo frames per turn, our method)
pairs = [("standard", 2, "sphere"), ("accelerated", 2, "relaxed"), ("batch", 3, "cone"), ("approx", 4, "cone-lerp")]
times = {}
evals = {}
stats = tempfile.mktemp(suffix=".json")
for _ in range(rounds):
    for dm, frames, om in pairs:
        out = subprocess.run([demo, dm, str(frames)], capture_output=True, text=True, check=True)
        line = json.loads(out.stdout.strip().splitlines()[-1])
        times.setdefault(dm, []).extend(line["frame_ms"])
        evals[dm] = line["sdf_evals_per_pixel"]
        for threads in (1, 2):
            subprocess.run([ours, "render", "levels/seed_demo.rhai", "--method", om, "--threads", str(threads),
                            "--frames", "8", "--stats", stats], stdout=subprocess.DEVNULL, check=True)
            s = json.load(open(stats))
            times.setdefault((om, threads), []).extend(s["frame_ms"][1:])
            evals[om] = s["sdf_evals_per_pixel"]
med = {k: statistics.median(v) for k, v in times.items()}
print("| demo method | demo ms (1 thread) | evals/px | ours | ms, 1 thread | ms, 2 threads | evals/px | demo / ours, 2 threads |")
print("|---|---|---|---|---|---|---|---|")
for dm, _, om in pairs:
    print(f"| {dm} | {med[dm]:.1f} | {evals[dm]:.2f} | `{om}` | {med[(om, 1)]:.2f} | {med[(om, 2)]:.2f} | "
          f"{evals[om]:.3f} | {med[dm] / med[(om, 2)]:.1f}x |")
PY
