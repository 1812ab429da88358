#!/usr/bin/env bash
# Run every test of the workspace (release profile, the one the game and benchmarks use).
set -euo pipefail
cd "$(dirname "$0")"
scripts/deps.sh
cargo test --release --workspace "$@"
