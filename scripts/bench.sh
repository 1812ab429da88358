#!/usr/bin/env bash
# Benchmark table for docs/performance.md: every method on a level at 1280x720, 1 and 2 threads, N frames each,
# via `render --stats`. Usage: scripts/bench.sh [LEVEL] [FRAMES]   (default: levels/seed_demo.rhai, 20)
set -euo pipefail
cd "$(dirname "$0")/.."
level=${1:-levels/seed_demo.rhai}
frames=${2:-20}
cargo build --release -q
bin=target/release/game
out=$(mktemp -d)
echo "| method | threads | median ms | SDF evals/pixel | steps/pixel | interpolated |"
echo "|---|---|---|---|---|---|"
for threads in 1 2; do
  for method in sphere relaxed cone cone-lerp; do
    "$bin" render "$level" --method "$method" --threads "$threads" --frames "$frames" --stats "$out/s.json" >/dev/null
    python3 - "$out/s.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"| {s['method']} | {s['threads']} | {s['frame_ms_median']:.1f} | {s['sdf_evals_per_pixel']:.3f} | {s['steps_per_pixel']:.3f} | {100*s['interpolated_fraction']:.1f}% |")
PY
  done
done
rm -rf "$out"
