#!/usr/bin/env bash
# The GPU path's figures on a real GPU, in one run (≤ 8 minutes on an H100): `bench solvers`'s
# kernel rows, `bench forward` at 1280 × 720 for 10 000 and 10⁶ virtual vertices, and the toy
# room report's accuracy-vs-time table with its GPU rows. Writes into ${OUT:-gpu-bench}/.
#
# On the project's device machine (no registry there): build here first,
#   cargo build --release
# then carry target/release/catoptric (and the Vulkan loader, see the device notes) and run
#   bash scripts/gpu_bench.sh target/release/catoptric
set -euo pipefail
bin=${1:-target/release/catoptric}
out=${OUT:-gpu-bench}
mkdir -p "$out"
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
command -v nvidia-smi > /dev/null && nvidia-smi --query-gpu=name,driver_version --format=csv | tee "$out/gpu.csv"
# The kernel alone: points/s of GPU time (timestamps) and of the host's wall time.
timeout 120 "$bin" bench solvers --points 1000000 --repeats 7 --only "gpu-kernel" --device gpu --json > "$out/solvers.json"
timeout 120 "$bin" bench solvers --points 1000000 --repeats 7 --only "gpu-kernel" --device gpu | tee "$out/solvers.txt"
# Whole frames: 10 000 and 10⁶ virtual vertices at 720p, CPVV off and on; then the CPU beside it.
# Each GPU row carries gpu_traffic (submissions, bytes uploaded, bytes read back: the median
# frame's) and the GPU's own pass times (stage_medians_ms: project_gpu, *_visibility_gpu).
for device in gpu cpu; do
  timeout 150 "$bin" bench forward scenes/toy_room.toml --width 1280 --height 720 --vertices 10000,1000000 \
    --frames 12 --device "$device" --json > "$out/forward-$device.json"
done
# The report's table with its GPU rows (small sweep: the table, not the plots, is the point).
timeout 150 "$bin" report scenes/toy_room.toml --repeats 5 --levels 8,32 --targets 0.5,0.1 --device gpu --out "$out/report" | tee "$out/report.txt"
echo "done: $out"
