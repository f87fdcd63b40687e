#!/usr/bin/env bash
# Adversarial inputs at the type limits, each run under a 1 GiB address-space limit: every one
# must exit 2 (bad input) with a message, never panic (101), abort (134) or run out of memory.
# Usage: scripts/adversarial.sh path/to/catoptric
set -uo pipefail
bin=$(realpath "$1")
root=$(cd "$(dirname "$0")/.." && pwd)
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
base='[camera]
eye = [3.0, 0.0, 1.0]
target = [0.0, 0.0, 0.0]
fov_y_deg = 40.0
resolution = [64, 48]

[mirror]
shape = "sphere"
radius = 1.0
'
quad='[[objects]]
kind = "quad"
size = [2.0, 2.0]
position = [0.0, 0.0, -1.5]
'
printf '%s\n%s\n[tessellation]\nbase_level = 4294967295\nmax_level = 4294967295\n' "$base" "$quad" > levels.toml
printf '%s\n%s\n[tessellation]\nbase_level = 4096\nmax_level = 4096\n' "$base" "$quad" > cap.toml
printf '%s\n%s\n[tessellation]\nvertex_cap = 9223372036854775807\n' "$base" "$quad" > vcap.toml
printf '%s\n[[objects]]\nkind = "mesh"\npath = "/dev/zero"\n' "$base" > devzero.toml
printf '%s\n%stexture = "huge.png"\n' "$base" "$quad" > png.toml
printf '%s\n%stessellation = 4294967295\n' "$base" "$quad" > objlevel.toml
printf '%s\n[mirror]\nshape = "raw"\ncoefficients = [0.0, 0.0, 0.0]\nz_range = [-1.0, 1.0]\n' "$(printf '%s' "$base" | head -6)" > line.toml
# A 20000 x 20000 1-bit PNG in under 100 bytes.
python3 - <<'PY'
import struct, zlib
def chunk(kind, data):
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xffffffff)
png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 20000, 20000, 1, 0, 0, 0, 0))
png += chunk(b"IDAT", zlib.compress(b"")) + chunk(b"IEND", b"")
open("huge.png", "wb").write(png)
PY
printf 'x,y,z\n1,2,3\n' > in.csv
fail=0
run() {
  local rc
  ( ulimit -v 1048576; "$bin" "$@" > out.txt 2> err.txt ); rc=$?
  if [ "$rc" -ne 2 ]; then
    echo "FAIL (exit $rc, want 2): catoptric $*"; head -3 err.txt; fail=1
  fi
}
for s in levels cap vcap devzero png objlevel line; do
  run check "$s.toml"
  run render "$s.toml" --out r
done
run report "$root/scenes/hard/grazing.toml" --levels 4294967295 --out r
run report "$root/scenes/hard/grazing.toml" --spp 0 --out r
run sweep "$root/scenes/hard/grazing.toml" --tessellation 4294967295 --out r
run sweep "$root/scenes/hard/grazing.toml" --merge --out r
run render "$root/scenes/hard/grazing.toml" --frames 4294967295 --out r
run bench solvers --points 0
run bench reference --repeats 0
run project --quadric 0,0,0 --z-range -1,1 --eye 0,0,3 --points in.csv --out o.csv
run project --quadric 1,0,1 --eye 0,0,3 --points in.csv --out in.csv
# Above the memory budget: a 4096 x 3072 render (2 GiB), 2^32 benchmark points, a device as CSV,
# a scene file above its size cap.
printf '%s\n%s\n' "$(printf '%s' "$base" | sed 's/resolution = .*/resolution = [4096, 3072]/')" "$quad" > big.toml
run render big.toml --out r
run render big.toml --method reference --out r
run bench solvers --points 4294967295
run project --quadric 1,0,1 --eye 0,0,3 --points /dev/zero --out o.csv
head -c 5000000 /dev/zero | tr '\0' '#' > long.toml
run check long.toml
if [ "$fail" -ne 0 ]; then exit 1; fi
echo "adversarial inputs: every case exits 2 under a 1 GiB address-space limit"
