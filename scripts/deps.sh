#!/usr/bin/env bash
# Install the system packages the game crate links against (ALSA for audio, udev for gamepads),
# and any further packages named as arguments (CI adds `xvfb`, the X server the window test runs
# the game under), if any is missing. Safe to run repeatedly; needs root or sudo when something
# must be installed.
set -euo pipefail
need=()
for pkg in libasound2-dev libudev-dev pkg-config "$@"; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  echo "installing system packages: ${need[*]}" >&2
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  $sudo_cmd apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo_cmd apt-get install -y -qq "${need[@]}" >/dev/null
fi
