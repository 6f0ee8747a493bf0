#!/usr/bin/env bash
# The distributed back end (MUMPS over MPI) against the multifrontal LU:
# 1. per bundle, the Navier-Stokes saddle point at a real and a complex shift
#    factored once: factor time, one-column and 16-column solve, factor
#    memory per rank (the multifrontal LU; MUMPS on 1 and 2 ranks);
# 2. the whole default solve on each engine (time, peak memory of rank 0 and
#    of the other rank);
# 3. what a cluster would see: MUMPS's own estimates, from its analysis only,
#    of the factor memory per rank on 1, 2, 4, 8, 16 ranks (oversubscribed
#    here) for the largest 3-D level, and rank 0's own memory.
# Needs a build with --features mumps and MPI (docs/distributed.md).
# Usage: scripts/bench_distributed.sh [LEVEL ...]   (reactor levels; default paper fine finer)
#   WHOLE="paper fine"   levels whose whole default solve is run on each engine
#   LEVEL3D="coarse"     the built-in 3-D channel's levels (Re 100); LEVEL3D= skips them
set -euo pipefail
cd "$(dirname "$0")/.."
command -v mpirun > /dev/null || { echo "NOTICE: needs MPI's mpirun (apt-get install openmpi-bin libopenmpi-dev libmumps-dev)"; exit 0; }
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
cargo build --release -q -p solve --features mumps
cargo build --release -q -p assemble
cargo build --release -q --features mumps --example mumps_lu
levels=("$@"); [ ${#levels[@]} -eq 0 ] && levels=(paper fine finer)
whole=${WHOLE-paper fine}
level3d=${LEVEL3D-coarse}
tmp=${BENCH_DIR:-$(mktemp -d)}; mkdir -p "$tmp"
ex=target/release/examples/mumps_lu
bundles=()
for l in "${levels[@]}"; do
  [ -f "$tmp/reactor-$l/problem.json" ] || target/release/assemble --level "$l" --out "$tmp/reactor-$l" --quiet
  bundles+=("reactor-$l")
done
for l in $level3d; do
  [ -f "$tmp/cyl3d-$l/problem.json" ] || target/release/assemble --geometry cylinder3d --level "$l" --re 100 --out "$tmp/cyl3d-$l" --quiet
  bundles+=("cyl3d-$l")
done
echo "Measured $(date -u +%F) on commit $(git rev-parse --short HEAD) (\`scripts/bench_distributed.sh\`, one run each; MB = 10^6 bytes):"
echo
echo "| bundle | n | shift | engine | ranks | factor s | solve 1 col s | solve 16 col s | factor MB per rank |"
echo "| --- | ---: | --- | --- | ---: | ---: | ---: | ---: | ---: |"
row() { # bundle engine ranks line...
  python3 - "$@" <<'PY'
import sys, re
b, lines = sys.argv[1], sys.argv[2:]
n = re.search(r"n = (\d+)", lines[0]).group(1)
for l in lines[1:]:
    f = l.split()
    eng = "multifrontal" if f[0] == "mf" else "MUMPS"
    ranks = "1" if f[0] == "mf" else f[1]
    print(f"| {b} | {int(n):,} | {f[2]} | {eng} | {ranks} | {float(f[4]):.2f} | {float(f[6]):.4f} | {float(f[8]):.4f} | {float(f[10]):.0f} |".replace(",", " "))
PY
}
for b in "${bundles[@]}"; do
  mapfile -t out < <($ex "$tmp/$b" mf | grep -E "^(n =|mf )")
  row "$b" "${out[@]}"
  for r in 1 2; do
    mapfile -t out < <(mpirun -n $r $ex "$tmp/$b" mumps | grep -E "^(n =|mumps )")
    row "$b" "${out[@]}"
  done
done
echo
echo "The whole default solve (\`solve BUNDLE --out D\`) on each engine:"
echo
echo "| bundle | engine | ranks | total s | factorizations s | solves s | spectra s | peak GiB rank 0 | peak GiB rank 1 | K against the default |"
echo "| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
for l in $whole; do
  b="reactor-$l"; [ -d "$tmp/$b" ] || continue
  for cfg in "multifrontal 1" "mumps 1" "mumps 2"; do
    set -- $cfg; eng=$1; r=$2; d="$tmp/k-$b-$eng$r"; rm -f "$tmp"/rss.*
    cmd=(sh -c 'exec /usr/bin/time -f %M -o "$0/rss.${OMPI_COMM_WORLD_RANK:-0}" "$@"' "$tmp" target/release/solve "$tmp/$b" --out "$d" --quiet --lu "$eng")
    if [ "$eng" = mumps ]; then mpirun -n "$r" "${cmd[@]}" > /dev/null 2>&1 || true; else "${cmd[@]}" > /dev/null 2>&1 || true; fi
    python3 - "$b" "$eng" "$r" "$d" "$tmp" "$tmp/k-$b-multifrontal1" <<'PY'
import json, sys, os
import numpy as np, scipy.io
b, eng, r, d, tmp, base = sys.argv[1:7]
rep = json.load(open(d + "/report.json")); s = rep["seconds"]
def rss(k):
    p = f"{tmp}/rss.{k}"
    return f"{int(open(p).read().split()[-1]) / 2**20:.2f}" if os.path.exists(p) else ""
k = np.asarray(scipy.io.mmread(d + "/K.mtx")); k0 = np.asarray(scipy.io.mmread(base + "/K.mtx"))
print(f"| {b} | {eng} | {r} | {s['total']:.1f} | {s['factorizations']:.1f} | {s['solves']:.1f} | {s.get('spectra', 0):.1f} | "
      f"{rss(0)} | {rss(1)} | {np.linalg.norm(k - k0) / np.linalg.norm(k0):.1e} |")
PY
  done
done
for l in $level3d; do
  echo
  echo "MUMPS's estimates from its analysis alone (no factorization), cyl3d-$l, the saddle point at q = -1:"
  echo
  echo "| ranks | real: factor MB per rank (max) | real: all ranks | complex: per rank | complex: all ranks | per rank / one rank's |"
  echo "| ---: | ---: | ---: | ---: | ---: | ---: |"
  one=""
  for r in 1 2 4 8 16; do
    mapfile -t out < <(mpirun -n $r $ex "$tmp/cyl3d-$l" analysis | grep "^estimate")
    line=$(python3 - "$r" "${out[@]}" <<'PY'
import sys
r = sys.argv[1]; re_, co = sys.argv[2].split(), sys.argv[3].split()
print(r, re_[4], re_[6], co[4], co[6])
PY
)
    set -- $line
    [ -z "$one" ] && one=$2
    python3 -c "import sys; r,a,b,c,d,o=sys.argv[1:7]; print(f'| {r} | {float(a):.0f} | {float(b):.0f} | {float(c):.0f} | {float(d):.0f} | {float(a)/float(o):.2f} |')" "$@" "$one"
  done
done
