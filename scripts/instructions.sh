#!/usr/bin/env bash
# Instructions per frame of one level and method at one thread, counted by valgrind's callgrind:
# the same count for the same binary and inputs whatever else the machine is doing, so a change's
# effect can be judged without the host's speed phases (frame times here move by up to 2x within
# seconds). The count is (3 frames − 1 frame) / 2, so loading and compiling the level cancel out.
#
# Usage: scripts/instructions.sh LEVEL METHOD [BINARY] [render options...]
#   e.g. scripts/instructions.sh levels/seed_demo.rhai cone-lerp
#        scripts/instructions.sh proc:1 cone /tmp/old-game --size 640x360
# BINARY defaults to target/release/game (build it first: cargo build --release). Needs valgrind.
# valgrind cannot run AVX-512 code, nor AMD's SSE4a (`insertq`), which `target-cpu=native` emits
# on hosts that have them: there the default binary is an x86-64-v3 (AVX2) build in target/v3,
# built (or brought up to date) here, so counts from such hosts compare with each other, not with
# counts of native builds elsewhere.
set -euo pipefail
cd "$(dirname "$0")/.."
level=${1:?usage: scripts/instructions.sh LEVEL METHOD [BINARY] [render options...]}
method=${2:?usage: scripts/instructions.sh LEVEL METHOD [BINARY] [render options...]}
bin=${3:-}
if [[ -z $bin ]]; then
  if grep -qwE 'avx512f|sse4a' /proc/cpuinfo 2>/dev/null; then
    bin=target/v3/release/game
    RUSTFLAGS="-C target-cpu=x86-64-v3" cargo build --release -p game --target-dir target/v3 >&2
  else
    bin=target/release/game
  fi
fi
shift $(($# < 3 ? $# : 3))
command -v valgrind >/dev/null || { echo "valgrind not found (apt-get install valgrind)" >&2; exit 1; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
count() {
  local frames=$1
  shift
  if ! valgrind --tool=callgrind --callgrind-out-file="$work/out" "$bin" render "$level" \
    --method "$method" --threads 1 --frames "$frames" "$@" >/dev/null 2>"$work/log"; then
    echo "valgrind could not run $bin render $level:" >&2
    grep -v '^==' "$work/log" | tail -5 >&2
    exit 1
  fi
  sed -n 's/.*refs: *\([0-9,]*\).*/\1/p' "$work/log" | tr -d ,
}
one=$(count 1 "$@")
three=$(count 3 "$@")
echo "$level $method: $(((three - one) / 2)) instructions per frame"
