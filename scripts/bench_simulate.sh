#!/usr/bin/env bash
# Benchmark of the simulations (issue 15): time per step and peak memory of
# `solve simulate` (linear, Crank-Nicolson: one factorization per run, then
# two triangular solves per step) and `assemble simulate` (nonlinear, BDF2:
# a factorization of the Navier-Stokes Jacobian per Newton iteration) on the
# paper level of the reactor (Set V) and on a cylinder level (default
# `medium`, Re 100), each with the feedback `solve` computes for it.
# Usage: scripts/bench_simulate.sh [CYLINDER_LEVEL [STEPS]]
set -euo pipefail
cd "$(dirname "$0")/.."
LEVEL=${1:-medium}; STEPS=${2:-20}
cargo build --release -q -p solve -p assemble
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
A=./target/release/assemble; S=./target/release/solve
row() {
  python3 - "$1" "$2" "$3" <<'PY'
import json, sys
r = json.load(open(sys.argv[2] + "/simulation.json"))
runs = r.get("runs") or {k: r[k] for k in ("open", "closed") if r.get(k)}
for name, v in runs.items():
    steps = v["steps"]
    per = v.get("seconds_per_step") or v["seconds"] / max(steps, 1)
    print(f"{sys.argv[1]:<34} {sys.argv[3]:<9} {name:<6} steps={steps:>5} {1e3*per:8.1f} ms/step  "
          f"total={r['seconds']['total']:.1f}s peak={r['peak_memory_bytes']/2**20:.0f}MiB")
PY
}
$A --level paper --re 10 --sc 10 --out "$out/reactor" -q
$S "$out/reactor" --out "$out/reactor-K" --quiet
$S simulate "$out/reactor" --k "$out/reactor-K/K.mtx" --t-end 2 --dt 0.01 --out "$out/r-lin" --quiet
row "reactor paper, Set V" "$out/r-lin" linear
$A simulate "$out/reactor" --k "$out/reactor-K/K.mtx" --t-end "$(python3 -c "print($STEPS*0.05)")" --dt 0.05 --out "$out/r-nl" --quiet
row "reactor paper, Set V" "$out/r-nl" nonlinear
$A --geometry cylinder --level "$LEVEL" --re 100 --sc 1 --out "$out/cyl" -q
$S "$out/cyl" --out "$out/cyl-K" --quiet
$S simulate "$out/cyl" --k "$out/cyl-K/K.mtx" --t-end 2 --dt 0.005 --out "$out/c-lin" --quiet
row "cylinder $LEVEL, Re 100" "$out/c-lin" linear
$A simulate "$out/cyl" --k "$out/cyl-K/K.mtx" --t-end "$(python3 -c "print($STEPS*0.01)")" --dt 0.01 --out "$out/c-nl" --quiet
row "cylinder $LEVEL, Re 100" "$out/c-nl" nonlinear
