#!/usr/bin/env bash
# The README's three viewer screenshots (docs/images/view_*.png), each a scripted `catoptric
# view` session in a window on a virtual display: an orbit; the error overlay of that view;
# CPVV drift (refresh every 96 frames, a small orbit, the difference to the reference ×4).
# Usage: scripts/view_screenshots.sh [path/to/catoptric]   (needs xvfb-run; Debian: xvfb xauth)
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/catoptric}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$tmp}
printf '0 drag 140 -40\n' > "$tmp/orbit.txt"
printf '0 drag 140 -40\n1 key E\n2 wait-overlay\n' > "$tmp/overlay.txt"
printf '0 key ]\n0 key ]\n0 key ]\n0 key ]\n1 drag 30 -5\n2 key R\n2 key R\n2 wait-overlay\n' > "$tmp/cpvv_drift.txt"
for shot in orbit:2 overlay:3 cpvv_drift:3; do
  name=${shot%%:*}
  xvfb-run -a -s "-screen 0 1024x768x24" "$bin" view scenes/toy_room.toml --device cpu \
    --width 640 --height 360 --script "$tmp/$name.txt" --exit-after "${shot##*:}" \
    --screenshot "docs/images/view_$name.png" --out "$tmp/out"
done
