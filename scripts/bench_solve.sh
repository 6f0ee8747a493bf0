#!/usr/bin/env bash
# Benchmark of `solve`. Prints, from each report.json, Newton and ADI steps, the
# final normalized Riccati residual, time by phase, factorizations, solves and
# peak memory, and ratios between variants of one run (the machines are noisy:
# compare ratios, not absolute times).
#   1. the external Re 300 data from Feed0 (M-M.E.S.S. 3.0 with its demo
#      settings: 70 s, 9 Newton / 422 ADI steps to a residual of 6e-11):
#      the default (residual form, inexact Newton), Kleinman's form (the
#      paper's Algorithm 1) at tol_ADI 1e-7 and at 1e-12, and 2 threads;
#   2. the largest bundle that fits: the reactor at level LEVEL (default
#      `paper`, Set V), assembled here, default vs Kleinman, 1 vs 2 threads;
#   3. a synthetic coupled bundle.
# Usage: scripts/bench_solve.sh [LEVEL [NX NY]]
set -euo pipefail
cd "$(dirname "$0")/.."
LEVEL=${1:-paper}; NX=${2:-200}; NY=${3:-130}
cargo build --release -q -p solve -p assemble
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
show() {
  python3 - "$1" "$2" <<'PY'
import json, sys
r = json.load(open(sys.argv[2] + "/report.json"))
s, c = r["seconds"], r["counts"]
print(f"{sys.argv[1]:<34} n={r['sizes']['n']:>7} newton={r['newton_steps']:>2} adi={r['adi_steps_total']:>5} "
      f"res={r['final_residual']:.1e} total={s['total_so_far']:.2f}s fact={s['factorizations']+s['setup_factorizations']:.2f}s "
      f"solves={s['solves']:.2f}s shifts={s['shifts']:.2f}s  #fact={c['factorizations_real']}+{c['factorizations_complex']}c "
      f"#solves={c['solves']} peak={r['peak_memory_bytes']/2**20:.0f}MiB factors={c['peak_factor_bytes']/2**20:.0f}MiB")
PY
}
. scripts/bench_lib.sh
if [ -f ../shared/data/nse-cylinder-lvl1/re300_A.mtx ]; then
  b=matrices/nse-re300
  ./target/release/solve $b --out "$out/a" --quiet && show "re300 Feed0 default" "$out/a"
  ./target/release/solve $b --out "$out/b" --quiet --newton-form kleinman && show "re300 Kleinman tol_ADI=1e-7" "$out/b"
  ./target/release/solve $b --out "$out/c" --quiet --newton-form kleinman --adi-tol 1e-12 && show "re300 Kleinman tol_ADI=1e-12" "$out/c"
  ./target/release/solve $b --out "$out/d" --quiet --threads 2 && show "re300 default, 2 threads" "$out/d"
  ratio "Kleinman 1e-12 / default (both reach ~1e-11)" "$out/c" "$out/a"
  ratio "2 threads / 1 thread" "$out/d" "$out/a"
else
  echo "NOTICE: ../shared/data absent: skipping the Re 300 benchmark"
fi
./target/release/assemble --level "$LEVEL" --re 10 --sc 10 --out "$out/reactor" -q
./target/release/solve "$out/reactor" --out "$out/e" --quiet && show "reactor $LEVEL Set V default" "$out/e"
./target/release/solve "$out/reactor" --out "$out/f" --quiet --newton-form kleinman --no-inexact && show "reactor $LEVEL Set V Algorithm 1" "$out/f"
./target/release/solve "$out/reactor" --out "$out/g" --quiet --threads 2 && show "reactor $LEVEL Set V, 2 threads" "$out/g"
ratio "Algorithm 1 / default" "$out/f" "$out/e"
ratio "2 threads / 1 thread" "$out/g" "$out/e"
./target/release/assemble synthetic --nx "$NX" --ny "$NY" --out "$out/syn" >/dev/null
./target/release/solve "$out/syn" --out "$out/h" --quiet && show "synthetic ${NX}x${NY} coupled" "$out/h"
