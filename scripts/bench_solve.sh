#!/usr/bin/env bash
# Benchmark of `solve`, both methods, against the goals of issue 14. Prints,
# from each report.json, the method, Newton/RADI steps, the final normalized
# Riccati residual, time by phase, factorizations, solves and peak memory,
# and ratios: between the methods of one run, and to the reference figures
# (the machines are noisy: compare ratios, not absolute times).
#   1. the external Re 300 data (from Feed0 for Newton; RADI ignores it) to a
#      residual of 1e-10: the default (auto: RADI), Newton, RADI with Penzl's
#      shifts cycled; against M-M.E.S.S.'s best method on it (RADI,
#      mess_lrradi with its demo settings: 34.7 s; goal: 30x) and this
#      tool's figure before RADI (Newton, 5.0 s);
#   2. the reactor at level LEVEL (default `paper`, Set V, λ = 1) with the
#      default options, both methods, with and without the final spectrum
#      (goal: under 10 s and 1.5 GiB; before: Newton 22.5 s, 2.1 GiB);
#   3. with FINE=1 also the `fine` level, both methods without spectra, and
#      the growth paper -> fine (goal: at most 5x in time, 8 GiB); with
#      FINER=1 the `finer` level (n = 529 181), RADI without spectra (within
#      20 GiB); with STUDY=1 the paper study (`solve study studies/paper.json`,
#      goal: under half of its 394 s);
#   4. a synthetic coupled bundle.
# Usage: [FINE=1] [FINER=1] [STUDY=1] scripts/bench_solve.sh [LEVEL [NX NY]]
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
steps = f"newton={r['newton_steps']:>2} adi={r['adi_steps_total']:>5}" if r["method"] == "newton" else f"radi={len(r['radi_steps']):>4}      "
print(f"{sys.argv[1]:<40} {r['method']:<6} n={r['sizes']['n']:>7} {steps} "
      f"res={r['final_residual']:.1e} total={s['total_so_far']:.2f}s fact={s['factorizations']+s['setup_factorizations']:.2f}s "
      f"solves={s['solves']:.2f}s shifts={s['shifts']:.2f}s spectra={s.get('spectra', 0):.2f}s #fact={c['factorizations_real']}+{c['factorizations_complex']}c "
      f"#solves={c['solves']} peak={r['peak_memory_bytes']/2**20:.0f}MiB factors={c['peak_factor_bytes']/2**20:.0f}MiB")
PY
}
# against LABEL SECONDS DIR: SECONDS / total(DIR)
against() { python3 -c "import sys; print(f'  {sys.argv[1]}: {float(sys.argv[2])/float(sys.argv[3]):.1f}x')" "$1" "$2" "$(total "$3")"; }
peak() { python3 -c "import json,sys; print(f\"  peak memory {sys.argv[2]}: {json.load(open(sys.argv[1]+'/report.json'))['peak_memory_bytes']/2**30:.2f} GiB (goal {sys.argv[3]} GiB)\")" "$1" "$2" "$3"; }
. scripts/bench_lib.sh
S=./target/release/solve
if [ -f ../shared/data/nse-cylinder-lvl1/re300_A.mtx ]; then
  b=matrices/nse-re300
  $S $b --out "$out/a" --quiet --residual-tol 1e-10 && show "re300 default (auto)" "$out/a"
  $S $b --out "$out/b" --quiet --residual-tol 1e-10 --method newton && show "re300 Newton from Feed0" "$out/b"
  $S $b --out "$out/c" --quiet --residual-tol 1e-10 --method radi --radi-shifts penzl && show "re300 RADI, Penzl's shifts cycled" "$out/c"
  $S $b --out "$out/d" --quiet --residual-tol 1e-10 --no-spectra --method radi && show "re300 RADI, no spectra" "$out/d"
  ratio "Newton / default" "$out/b" "$out/a"
  ratio "Penzl cycled / Hamiltonian shifts" "$out/c" "$out/a"
  against "M-M.E.S.S. RADI (34.7 s) / default (goal 30x)" 34.7 "$out/a"
  against "M-M.E.S.S. RADI (34.7 s) / default without spectra" 34.7 "$out/d"
  against "before RADI (Newton, 5.0 s) / default" 5.0 "$out/a"
else
  echo "NOTICE: ../shared/data absent: skipping the Re 300 benchmark"
fi
./target/release/assemble --level "$LEVEL" --re 10 --sc 10 --out "$out/reactor" -q
$S "$out/reactor" --out "$out/e" --quiet && show "reactor $LEVEL Set V default (auto)" "$out/e"
$S "$out/reactor" --out "$out/f" --quiet --method newton && show "reactor $LEVEL Set V Newton" "$out/f"
$S "$out/reactor" --out "$out/g" --quiet --no-spectra --method radi && show "reactor $LEVEL RADI, no spectra" "$out/g"
$S "$out/reactor" --out "$out/h" --quiet --no-spectra --method newton && show "reactor $LEVEL Newton, no spectra" "$out/h"
ratio "Newton / default" "$out/f" "$out/e"
ratio "Newton / RADI, no spectra" "$out/h" "$out/g"
against "before (Newton 22.5 s) / default" 22.5 "$out/e"
against "goal (10 s) / default" 10 "$out/e"
peak "$out/e" "default" 1.5
if [ "${FINE:-0}" = 1 ]; then
  ./target/release/assemble --level fine --re 10 --sc 10 --out "$out/fine" -q
  $S "$out/fine" --out "$out/i" --quiet --no-spectra --method radi && show "reactor fine RADI, no spectra" "$out/i"
  $S "$out/fine" --out "$out/j" --quiet --no-spectra --method newton && show "reactor fine Newton, no spectra" "$out/j"
  ratio "growth paper -> fine, RADI (goal <= 5)" "$out/i" "$out/g"
  ratio "growth paper -> fine, Newton" "$out/j" "$out/h"
  peak "$out/i" "fine RADI" 8
  rm -rf "$out/fine" "$out/i" "$out/j"
fi
if [ "${FINER:-0}" = 1 ]; then
  ./target/release/assemble --level finer --re 10 --sc 10 --out "$out/finer" -q
  $S "$out/finer" --out "$out/m" --quiet --no-spectra --method radi && show "reactor finer RADI, no spectra" "$out/m"
  peak "$out/m" "finer RADI" 20
  rm -rf "$out/finer" "$out/m"
fi
if [ "${STUDY:-0}" = 1 ]; then
  t0=$(date +%s.%N)
  ./target/release/solve study studies/paper.json --out "$out/study" --page "$out/study/page/results.md" --quiet
  t1=$(date +%s.%N)
  python3 -c "import sys; t=float(sys.argv[2])-float(sys.argv[1]); print(f'paper study: {t:.0f} s; before (394 s) / now: {394/t:.2f}x (goal 2x)')" "$t0" "$t1"
  rm -rf "$out/study"
fi
./target/release/assemble synthetic --nx "$NX" --ny "$NY" --out "$out/syn" >/dev/null
$S "$out/syn" --out "$out/k" --quiet && show "synthetic ${NX}x${NY} coupled (auto)" "$out/k"
$S "$out/syn" --out "$out/l" --quiet --method newton && show "synthetic ${NX}x${NY} coupled, Newton" "$out/l"
ratio "Newton / default" "$out/l" "$out/k"
