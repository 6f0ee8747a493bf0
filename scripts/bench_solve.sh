#!/usr/bin/env bash
# Benchmark of `solve`: the external Re 300 data (from Feed0) at the default and
# at a tight ADI tolerance, and a large synthetic coupled bundle.
# Prints time by phase, factorizations, solves and peak memory from report.json.
# Usage: scripts/bench_solve.sh [NX NY]   (synthetic grid, default 200 130)
set -euo pipefail
cd "$(dirname "$0")/.."
NX=${1:-200}; NY=${2:-130}
cargo build --release -q -p solve -p assemble
out=$(mktemp -d)
show() {
  python3 - "$1" "$2" <<'PY'
import json, sys
r = json.load(open(sys.argv[2] + "/report.json"))
s, c = r["seconds"], r["counts"]
print(f"{sys.argv[1]:<28} n={r['sizes']['n']:>7} newton={r['newton_steps']:>2} adi={r['adi_steps_total']:>5} "
      f"res={r['final_residual']:.1e} total={s['total_so_far']:.2f}s fact={s['factorizations']+s['setup_factorizations']:.2f}s "
      f"solves={s['solves']:.2f}s shifts={s['shifts']:.2f}s  #fact={c['factorizations_real']}+{c['factorizations_complex']}c "
      f"#solves={c['solves']} peak={r['peak_memory_bytes']/2**20:.0f}MiB factors={c['peak_factor_bytes']/2**20:.0f}MiB")
PY
}
if [ -f ../shared/data/nse-cylinder-lvl1/re300_A.mtx ]; then
  ./target/release/solve matrices/nse-re300 --out "$out/a" --quiet && show "re300 Feed0 tol_ADI=1e-7" "$out/a"
  ./target/release/solve matrices/nse-re300 --out "$out/b" --quiet --adi-tol 1e-12 && show "re300 Feed0 tol_ADI=1e-12" "$out/b"
else
  echo "NOTICE: ../shared/data absent: skipping the Re 300 benchmark"
fi
./target/release/assemble synthetic --nx "$NX" --ny "$NY" --out "$out/syn" >/dev/null
./target/release/solve "$out/syn" --out "$out/c" --quiet && show "synthetic ${NX}x${NY} coupled" "$out/c"
rm -rf "$out"
