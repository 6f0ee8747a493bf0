#!/usr/bin/env bash
# `solve controller` against `solve` alone: time and peak memory on the
# NAVIER Re 300 data (where ../shared/data is), the reactor's Set V (Re 10,
# Sc 10) and the 2-D cylinder wake at Re 100; per bundle the smallest order
# (of 2, 4, 8, 12, 16, 20, 40) whose plant + controller is certified stable, and the
# closed loop's decay rate (its rightmost real part) against the full state
# feedback's (A - B K). Prints a markdown table with the date and the commit.
# Usage: scripts/bench_controller.sh [LEVEL]   (reactor and cylinder level, default tiny)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p solve -p assemble
level=${1:-tiny}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
bundles=()
[ -f ../shared/data/nse-cylinder-lvl1/re300_A.mtx ] && bundles+=(matrices/nse-re300)
target/release/assemble --level "$level" --re 10 --sc 10 --out "$tmp/reactor-V" --quiet
target/release/assemble --geometry cylinder --level "$level" --re 100 --out "$tmp/wake" --quiet
bundles+=("$tmp/reactor-V" "$tmp/wake")
peak() { /usr/bin/time -f "%e %M" -o "$tmp/t" "$@" > /dev/null 2>&1 || true; cat "$tmp/t" | tail -1; }
echo "Measured $(date -u +%F) on commit $(git rev-parse --short HEAD) (\`scripts/bench_controller.sh $level\`, one run each):"
echo
echo "| bundle | n | solve s, GiB | solve controller s, GiB | ratio | resolved values | smallest stabilizing order | its rightmost Re | A - B K rightmost Re |"
echo "| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |"
for b in "${bundles[@]}"; do
  name=$(basename "$b")
  read -r ts ms < <(peak target/release/solve "$b" --out "$tmp/k-$name" --quiet)
  read -r tc mc < <(peak target/release/solve controller "$b" --out "$tmp/c-$name" --quiet)
  smallest=""; its=""
  for r in 2 4 8 12 16 20 40; do
    target/release/solve controller "$b" --out "$tmp/r-$name-$r" --order "$r" --quiet > /dev/null 2>&1 || true
    v=$(python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(r['closed_loop_stable'], r['closed_loop']['rightmost'][0][0])" "$tmp/r-$name-$r/controller.json" 2>/dev/null || echo "None nan")
    if [ "${v%% *}" = True ]; then smallest=$r; its=${v#* }; break; fi
  done
  target/release/solve spectrum "$b" --k "$tmp/k-$name/K.mtx" --out "$tmp/s-$name" --quiet > /dev/null 2>&1 || true
  python3 - "$name" "$tmp/c-$name/controller.json" "$tmp/s-$name/spectrum.json" "$ts" "$ms" "$tc" "$mc" "${smallest:-none}" "${its:-nan}" "$b" <<'PY'
import json, sys
name, cj, sj, ts, ms, tc, mc, smallest, its, b = sys.argv[1:11]
c = json.load(open(cj)); s = json.load(open(sj))
p = json.load(open(b + "/problem.json")); n = p["nv"] + p.get("nc", 0)
kre = s["spectrum"]["eigenvalues"][0]["re"]
gib = lambda kb: int(kb) / 2**20
print(f"| {name} | {n} | {float(ts):.1f} s, {gib(ms):.2f} | {float(tc):.1f} s, {gib(mc):.2f} | {float(tc)/float(ts):.1f} | "
      f"{len(c['characteristic_values'])} | {smallest} | {float(its):.3f} | {kre:.3f} |")
PY
done
