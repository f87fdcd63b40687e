#!/usr/bin/env bash
# Do two catoptric binaries write the same outputs? Renders frames 0-1 of every shipped scene with
# both renderers (the forward renderer with every output, the reference), and the default report on
# the toy room (two levels, one repeat), with each binary; then compares every file, timing
# values aside (below). Exits 1 on any difference. SKIP_RUN=1 compares an earlier WORK_DIR again.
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
    # Frames 0-1, or frame 0 of a scene that has one.
    local n frames
    n=$("$bin" check "$s" --json | python3 -c 'import json, sys; print(json.load(sys.stdin)["frames"])')
    frames=0..$((n < 2 ? n : 2))
    "$bin" render "$s" --method forward --frames $frames --device cpu --out "$out/$name/forward" > /dev/null
    "$bin" render "$s" --method reference --frames $frames --out "$out/$name/reference" > /dev/null
  done
  "$bin" report --repeats 1 --levels 2,4 --targets 0.5 --path-frames 3 --cpvv-frames 2 --device cpu --out "$out/report" > /dev/null
}

[ "${SKIP_RUN:-0}" = 1 ] || { run "$old" "$work/old"; run "$new" "$work/new"; }

# Every file of the old run against the new one: JSON with timing values left out (its keys, in
# order, compared too); CSV with timing columns left out; text with the numbers written with one
# to three decimals (the report's times, speeds and ratios) masked and the lines saying which
# method is fastest left out; the report's two plots of times (pareto.png, cpvv_speed.png) aside;
# every other file byte for byte.
python3 - "$work" <<'PY'
import csv, json, os, re, sys
work = sys.argv[1]
TIMING = re.compile(r"(ms|_s$|seconds|per_s|per_second|time|timings|threads|machine|date|median|worst|speedup|ratio)", re.I)
SHORT = re.compile(r"[0-9]+\.[0-9]{1,3}(?= ?[^ %0-9]|$)", re.M)
def clean(v):
    if isinstance(v, dict):
        return {k: clean(x) for k, x in v.items() if not TIMING.search(k)}
    if isinstance(v, list):
        return [clean(x) for x in v]
    return v
def shape(v):
    # Every key, in order, with the values left out: timing keys must stay the same too.
    if isinstance(v, dict):
        return [(k, shape(x)) for k, x in v.items()]
    if isinstance(v, list):
        return [shape(x) for x in v]
    return None
def table(path):
    rows = list(csv.reader(open(path, newline="")))
    keep = [k for k, name in enumerate(rows[0] if rows else []) if not TIMING.search(name)]
    return [[r[k] for k in keep if k < len(r)] for r in rows]
def text(path):
    # Which method is fastest is a timing too: those lines are left out.
    lines = [l for l in open(path).read().split("\n") if "fastest" not in l]
    return SHORT.sub("T", "\n".join(lines))
def same(rel, a, b):
    if rel.endswith(".json"):
        x, y = json.load(open(a)), json.load(open(b))
        return clean(x) == clean(y) and shape(x) == shape(y)
    if rel.endswith(".csv"):
        return table(a) == table(b)
    if rel.endswith((".md", ".html", ".txt", ".log", ".svg")):
        return text(a) == text(b)
    if rel.endswith(("pareto.png", "cpvv_speed.png")) and rel.startswith("report/"):
        return True
    return open(a, "rb").read() == open(b, "rb").read()
old, new = os.path.join(work, "old"), os.path.join(work, "new")
def files(root):
    return sorted(os.path.relpath(os.path.join(d, f), root) for d, _, fs in os.walk(root) for f in fs)
a, b = files(old), files(new)
bad = [f"only in old: {r}" for r in sorted(set(a) - set(b))]
bad += [f"only in new: {r}" for r in sorted(set(b) - set(a))]
bad += [f"differs: {r}" for r in a if r in b and not same(r, os.path.join(old, r), os.path.join(new, r))]
print("\n".join(bad))
print(f"{len(a)} files compared in {work}: {'DIFFERENT' if bad else 'same'}")
sys.exit(1 if bad else 0)
PY
