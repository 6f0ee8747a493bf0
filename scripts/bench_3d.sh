#!/usr/bin/env bash
# 3-D saddle points: bundles of the DFG 3-D channel written by another FE
# code (Gmsh + scikit-fem, tests/reference/skfem_dfg3d.py; pip install gmsh
# scikit-fem meshio scipy), and per mesh size H: the unknowns, the LU of the
# Navier-Stokes saddle point at a real shift with the multifrontal LU (what
# solve uses) and with the general LU (AMD of A^T A), and the default solve
# (time, peak memory, RADI steps, factorizations, the spectrum's share and
# verdict). Prints a markdown table with the date and the commit.
# Usage: scripts/bench_3d.sh [H ...]   (default: 0.08 0.06 0.053)
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -c "import gmsh, skfem, meshio, scipy" 2>/dev/null || {
  echo "NOTICE: needs python3 with gmsh, scikit-fem, meshio, scipy (pip install ...)"; exit 0; }
cargo build --release -q -p solve && cargo build --release -q --example lu_ordering
hs=("$@"); [ ${#hs[@]} -eq 0 ] && hs=(0.08 0.06 0.053)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "Measured $(date -u +%F) on commit $(git rev-parse --short HEAD) (\`scripts/bench_3d.sh\`, one run each):"
echo
echo "| h | n | multifrontal LU: factor s, memory | general LU: factor s, memory | solve s | peak GiB | RADI steps | factorizations | spectra share | verdict |"
echo "| ---: | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: | --- |"
for h in "${hs[@]}"; do
  b="$tmp/b$h"
  python3 tests/reference/skfem_dfg3d.py "$b" "$h" 100 > /dev/null 2>&1
  mf=$(target/release/examples/lu_ordering "$b" mf | tail -1)
  ata=$(target/release/examples/lu_ordering "$b" ata | tail -1)
  /usr/bin/time -f "%M" -o "$tmp/rss" target/release/solve "$b" --out "$tmp/k$h" --quiet > /dev/null 2>&1 || true
  python3 - "$h" "$tmp/k$h/report.json" "$tmp/rss" "$mf" "$ata" <<'PY'
import json, re, sys
h, rep, rss, mf, ata = sys.argv[1:6]
r = json.load(open(rep)); s = r["seconds"]; c = r["counts"]
def lu(line):
    t = re.search(r"numeric ([0-9.]+) s", line); m = re.search(r"memory \+([0-9]+) MiB", line)
    return f"{t.group(1)} s; {m.group(1)} MiB" if t and m else "failed"
peak = int(open(rss).read().split()[-1]) / 2**20
n = f"{r['sizes']['n'] + r['sizes']['np']:,}".replace(",", " ")
print(f"| {h} | {n} | {lu(mf)} | {lu(ata)} | {s['total']:.1f} | {peak:.2f} | "
      f"{r['iterations']} | {c['factorizations_real']} + {c['factorizations_complex']} complex | "
      f"{100 * s['spectra'] / s['total']:.0f} % | {r['closed_loop_verdict']} |")
PY
done
