#!/usr/bin/env bash
# The built-in DFG 3-D channel (assemble --geometry cylinder3d) per level at
# one Reynolds number: the unknowns, the assembly (steady Newton steps, time,
# peak memory, c_D), the open loop's rightmost eigenvalue, and the default
# solve from no K0 (time, peak memory, RADI steps, factorizations, the
# spectra's share, the closed loop's verdict). Prints a markdown table with
# the date and the commit.
# Usage: scripts/bench_cylinder3d.sh [RE [LEVEL ...]]   (default: 100 tiny coarse)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p assemble -p solve
re=${1:-100}; shift || true
levels=("$@"); [ ${#levels[@]} -eq 0 ] && levels=(tiny coarse)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "Measured $(date -u +%F) on commit $(git rev-parse --short HEAD) at Re $re (\`scripts/bench_cylinder3d.sh $re ${levels[*]}\`, one run each):"
echo
echo "| level | n (nv + np + nc) | Newton steps | assembly s | assembly GiB | c_D | open loop rightmost | start | solve s | solve GiB | RADI steps | factorizations | spectra share | verdict |"
echo "| --- | ---: | ---: | ---: | ---: | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | --- |"
for l in "${levels[@]}"; do
  b="$tmp/b"; k="$tmp/k"; rm -rf "$b" "$k"
  /usr/bin/time -f "%M" -o "$tmp/rss_a" target/release/assemble --geometry cylinder3d --level "$l" --re "$re" --out "$b" --quiet > /dev/null 2>&1
  /usr/bin/time -f "%M" -o "$tmp/rss_s" target/release/solve "$b" --out "$k" --quiet > /dev/null 2>&1 || true
  python3 - "$l" "$b/problem.json" "$k/report.json" "$tmp/rss_a" "$tmp/rss_s" <<'PY'
import json, sys
l, prob, rep, rss_a, rss_s = sys.argv[1:6]
p = json.load(open(prob)); r = json.load(open(rep))
gib = lambda f: int(open(f).read().split()[-1]) / 2**20
n = p["nv"] + p["np"] + p["nc"]
steps = sum(1 for s in p["steady"]["newton"] if not s["stokes"])
s = r["seconds"]; c = r["counts"]
ol = (r.get("spectra") or {}).get("open_loop") or {}
eig = (ol.get("eigenvalues") or [{}])[0]
right = f"{eig.get('re', float('nan')):.3f} ± {abs(eig.get('im', 0.0)):.3f}i" if eig else "-"
start = (r.get("initial_feedback") or {}).get("source", "zero")
print(f"| {l} | {n:,} | {steps} | {p['seconds']['total']:.0f} | {gib(rss_a):.2f} | "
      f"{p['coefficients']['c_D']:.4f} | {right} | {start} | {s['total']:.0f} | {gib(rss_s):.2f} | "
      f"{r['iterations']} | {c['factorizations_real']} + {c['factorizations_complex']} complex | "
      f"{100 * s['spectra'] / s['total']:.0f} % | {r['closed_loop_verdict']} |".replace(",", " "))
PY
done
