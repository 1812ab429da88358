#!/usr/bin/env bash
# How frame time grows with the number of objects: renders levels/stress_plaza.rhai with its object
# count set to each of COUNTS (the same generator, a square grown to keep the density), and writes
# docs/plaza_growth.csv, a markdown table on stdout and docs/plaza_growth.png (needs python3 with
# matplotlib: pip install matplotlib).
#
# Usage: scripts/plaza_growth.sh [BINARY] [FRAMES]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/game}
frames=${2:-10}
counts=(10 100 1000 2000 5000 10000 20000)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
csv=docs/plaza_growth.csv
echo "objects,visible,frame_ms_median,frame_ms_p99,cull_ms_median,march_ms_median,evals_per_pixel" > "$csv"
for n in "${counts[@]}"; do
  sed "s/^let count = [0-9]*;/let count = $n;/" levels/stress_plaza.rhai > "$work/plaza.rhai"
  "$bin" render "$work/plaza.rhai" --threads 2 --frames "$frames" --stats "$work/s.json" > /dev/null
  python3 - "$work/s.json" "$n" >> "$csv" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
f = sorted(s["frame_ms"])
p99 = f[min(len(f) - 1, int(round(0.99 * (len(f) - 1))))]
print(f'{sys.argv[2]},{s["visible_objects"]},{s["frame_ms_median"]:.2f},{p99:.2f},'
      f'{s["cull_ms_median"]:.3f},{s["march_ms_median"]:.2f},{s["sdf_evals_per_pixel"]:.3f}')
PY
done
python3 - "$csv" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
print("| objects | visible | median ms | p99 ms | cull+compile ms | march ms | evals/pixel |")
print("|---|---|---|---|---|---|---|")
for r in rows:
    print(f'| {r["objects"]} | {r["visible"]} | {r["frame_ms_median"]} | {r["frame_ms_p99"]} | '
          f'{r["cull_ms_median"]} | {r["march_ms_median"]} | {r["evals_per_pixel"]} |')
try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    sys.exit("(no matplotlib: table only)")
n = [int(r["objects"]) for r in rows]
fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
ax.plot(n, [float(r["frame_ms_median"]) for r in rows], "o-", label="frame, median")
ax.plot(n, [float(r["frame_ms_p99"]) for r in rows], "s--", label="frame, p99")
ax.plot(n, [float(r["cull_ms_median"]) for r in rows], "^-", label="cull + compile, median")
ax.axhline(16.7, color="grey", lw=0.8, ls=":", label="16.7 ms (60 FPS)")
ax.set_xscale("log")
ax.set_xlabel("objects in the scene")
ax.set_ylabel("time per frame (ms)")
ax.set_title("stress_plaza.rhai, 1280x720, 2 threads, cone-lerp")
ax.grid(True, which="both", alpha=0.3)
ax.legend(loc="upper left", fontsize=8)
fig.tight_layout()
fig.savefig("docs/plaza_growth.png")
PY
