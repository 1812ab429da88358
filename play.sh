#!/usr/bin/env bash
# Play the demo: installs missing system packages, builds in release mode and starts the game.
# Extra arguments go to the game (e.g. `./play.sh play --level levels/colonnade.rhai`).
set -euo pipefail
cd "$(dirname "$0")"
scripts/deps.sh
exec cargo run --release -- "$@"
