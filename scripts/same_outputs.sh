#!/usr/bin/env bash
# Do two catoptric binaries write the same outputs? Renders frames 0-1 of every shipped scene with
# both renderers (the forward renderer with every output, the reference), and the default report on
# the toy room (two levels, one repeat), with each binary; then compares every file byte for byte,
# except frame.json, metrics.json and the report's text, which are compared with their timing
# values (keys or lines naming ms, seconds or throughput) left out. Exits 1 on any difference.
#
#   bash scripts/same_outputs.sh OLD_BINARY NEW_BINARY [WORK_DIR]
set -euo pipefail
old=$1
new=$2
work=${3:-$(mktemp -d)}
cd "$(dirname "$0")/.."
scenes=$(ls scenes/*.toml scenes/hard/*.toml)

run() { # binary out_dir
  local bin=$1 out=$2
  for s in $scenes; do
    local name=${s#scenes/}
    name=${name%.toml}
    "$bin" render "$s" --method forward --frames 0..2 --device cpu --out "$out/$name/forward" > /dev/null
    "$bin" render "$s" --method reference --frames 0..2 --out "$out/$name/reference" > /dev/null
  done
  "$bin" report --repeats 1 --levels 2,4 --targets 0.5 --path-frames 3 --cpvv-frames 2 --device cpu --out "$out/report" > /dev/null
}

run "$old" "$work/old"
run "$new" "$work/new"

# JSON without timing values: keys that hold times (ms, s, per second) or machine facts dropped.
strip_json() {
  python3 - "$1" <<'EOF'
import json, re, sys
TIMING = re.compile(r"(ms|_s|seconds|per_s|per_second|time|timings|threads|machine|date|median|worst|speedup|ratio)", re.I)
def clean(v):
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items() if not TIMING.search(k)}
    if isinstance(v, list):
        return [clean(x) for x in v]
    return v
print(json.dumps(clean(json.load(open(sys.argv[1]))), sort_keys=True, indent=1))
EOF
}

status=0
checked=0
while IFS= read -r f; do
  rel=${f#"$work/old/"}
  g="$work/new/$rel"
  checked=$((checked + 1))
  if [ ! -e "$g" ]; then
    echo "only in old: $rel"; status=1; continue
  fi
  case "$f" in
    *.json)
      if ! diff -q <(strip_json "$f") <(strip_json "$g") > /dev/null; then
        echo "differs (timings aside): $rel"; status=1
      fi ;;
    *.md|*.html|*.csv|*.txt|*.log|*.svg)
      # Text with timings in it: lines naming a time or a speed-up left out.
      if ! diff -q <(grep -vE "ms|[0-9] ?s\b|×|speed|time|machine|date|thread" "$f") \
                   <(grep -vE "ms|[0-9] ?s\b|×|speed|time|machine|date|thread" "$g") > /dev/null; then
        echo "differs (timing lines aside): $rel"; status=1
      fi ;;
    *.png)
      # Images of timings (the report's plots) aside: every other image byte for byte.
      case "$rel" in
        report/*) ;;
        *) cmp -s "$f" "$g" || { echo "differs: $rel"; status=1; } ;;
      esac ;;
    *)
      cmp -s "$f" "$g" || { echo "differs: $rel"; status=1; } ;;
  esac
done < <(find "$work/old" -type f | sort)
extra=$(cd "$work/new" && find . -type f | sed 's|^\./||' | while read -r r; do [ -e "$work/old/$r" ] || echo "$r"; done)
if [ -n "$extra" ]; then
  echo "only in new: $extra"; status=1
fi
echo "$checked files compared in $work: $([ $status -eq 0 ] && echo same || echo DIFFERENT)"
exit $status
