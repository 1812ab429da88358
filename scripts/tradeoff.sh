#!/usr/bin/env bash
# Regenerate docs/tradeoff.md and its plots (docs/tradeoff/*.png): `game tradeoff` on every shipped
# level at 1280x720, each against a supersampled per-pixel reference with the level's lighting, and
# one table per level of the presets and the Pareto front. The full per-level reports (every
# configuration) stay in out/tradeoff/LEVEL/report.md.
#
# Usage: scripts/tradeoff.sh [FRAMES] [REFERENCE_SUPERSAMPLE] [REPEATS]
# (default: 2 frames per level, a 2x2 reference, each frame rendered 3 times and the fastest kept)
# A 4x4 reference frame of the colonnade at 1280x720 takes minutes on a 2-core machine, so the
# default is 2x2; pass 4 for the tighter one.
set -euo pipefail
cd "$(dirname "$0")/.."
frames=${1:-2}
ss=${2:-2}
repeats=${3:-3}
cargo build --release -q -p game
bin=target/release/game
commit=$(git rev-parse --short HEAD)
mkdir -p docs/tradeoff out/tradeoff
doc=docs/tradeoff.md
levels=(levels/seed_demo.rhai levels/colonnade.rhai levels/city_block.rhai levels/grotto.rhai
        levels/stress_plaza.rhai proc:1)
{
  echo "# Speed–accuracy trade-off and quality presets"
  echo
  echo "Measured at commit $commit ($(date -u +%Y-%m-%d)) by \`scripts/tradeoff.sh $frames $ss $repeats\`: \`game tradeoff\`"
  echo "on every shipped level at 1280x720, $frames frames along the level's first camera path, 2 threads,"
  echo "\`--quick\` (each knob at its ends and middle). Every configuration is compared with a reference"
  echo "traced per pixel (\`sphere\`, \`eps_scale\` 0.25, 2000 steps) at ${ss}x${ss} samples per pixel"
  echo "averaged in linear light, with the level's lighting: accuracy is closeness to the true image."
  echo "PSNR is over RGB of all frames; silhouette % is the share of pixels whose hit/miss differs from"
  echo "the reference; times are wall-clock medians over the frames of the fastest of $repeats renders each,"
  echo "on a shared 2-core machine (differences under ~30 %"
  echo "are noise; PSNR and evaluations are deterministic). Presets, all at \`eps_scale\` 0.5: \`low\` (0.5x resolution),"
  echo "\`medium\` (0.75x) and \`high\` (native) draw shadows and occlusion, \`ultra\` adds"
  echo "anti-aliasing. Rows that do the same work (equal images, evaluations and steps: a preset and the"
  echo "knob row it equals) are one point timed more than once and share the median of their times."
  echo "What these tables say about the presets is discussed in the performance journal"
  echo "(\`docs/performance.md\`, the entry of the commit above)."
  echo
} > "$doc"
for level in "${levels[@]}"; do
  name=$(basename "$level" .rhai)
  name=${name/:/}
  out=out/tradeoff/$name
  echo "tradeoff $level ..." >&2
  "$bin" tradeoff "$level" --out "$out" --size 1280x720 --frames "$frames" --quick \
    --reference-supersample "$ss" --repeats "$repeats" --threads 2 >&2
  cp "$out/pareto.png" "docs/tradeoff/$name.png"
  python3 - "$out/report.md" "$level" "$name" >> "$doc" <<'PY'
import sys
report, level, name = sys.argv[1], sys.argv[2], sys.argv[3]
text = open(report).read()
lines = text.split("\n")
# The report's own first paragraph (path, frames, reference) and its two short tables.
intro = next(l for l in lines if l.startswith("Path "))
def section(title):
    out, on = [], False
    for l in lines:
        if l.startswith("## "):
            on = l[3:].startswith(title)
            continue
        if on:
            out.append(l)
    return "\n".join(out).strip()
print(f"## `{level}`\n")
print(intro + "\n")
print(f"![Pareto plot of {level}](tradeoff/{name}.png)\n")
print("Presets:\n")
print(section("Presets") + "\n")
print("Pareto front (median ms against PSNR):\n")
print(section("Pareto front") + "\n")
PY
done
echo "wrote $doc" >&2
