#!/usr/bin/env bash
# The viewer's frame times against `bench forward` at the same size and settings, alternated
# three times (the machine is shared: compare within a round). The viewer orbits 1.5° a frame
# (the toy room's camera path speed) for 240 frames, CPVV on, the error overlay asked from
# frame 120 on (recomputed while the camera moves); bench forward renders the camera path at
# the same base level, CPVV on and off, the real-time RGB pass.
# Usage: scripts/view_bench.sh [path/to/catoptric] [WIDTH HEIGHT LEVEL]
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/catoptric}
w=${2:-640} h=${3:-360} level=${4:-8}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-$tmp}
# 1.5° = 0.02618 rad at 0.005 rad per pixel of drag.
{ for t in $(seq 0 239); do echo "$t drag 5.236 0"; done; echo "120 key E"; } > "$tmp/orbit.txt"
for round in 1 2 3; do
  echo "round $round"
  "$bin" view scenes/toy_room.toml --headless --device cpu --width "$w" --height "$h" \
    --script "$tmp/orbit.txt" --exit-after 240 --out "$tmp/out" 2>&1 | grep "frames on"
  "$bin" bench forward scenes/toy_room.toml --width "$w" --height "$h" --vertices 1200 \
    --levels "$level" --frames 48 --outputs rgb --device cpu 2>/dev/null | grep -E "^toy_room .* $level +distance"
done
