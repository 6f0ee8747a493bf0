#!/usr/bin/env bash
# Cost of the spectra and of the Bernoulli start within `solve` (issue: at
# most a third of the whole solve). For each run prints the time by phase
# from report.json: total, Newton, spectra (open loop / K0 / final K, with
# their factorizations), the initial feedback, the wasted attempt from zero
# where there was one, and the fraction spectra / total; and the same run with
# --no-spectra for the ratio.
#   1. the external Re 300 data: from Feed0, from no K0 (Bernoulli), the filter
#      equation from no initial gain;
#   2. the reactor at level LEVEL (default `paper`, Set V; stable: only the
#      final closed-loop check is paid), also with --lanes 1 (the shift-invert
#      runs and Penzl's Arnoldi processes one after the other; the LU's own
#      solves still use both cores) for the ratio of the two lanes.
# With OLD_SOLVE=path/to/an/older/solve the default runs are repeated with
# it, for "before and after" (its reports may lack the search region).
# Usage: [OLD_SOLVE=...] scripts/bench_spectra.sh [LEVEL]
set -euo pipefail
cd "$(dirname "$0")/.."
LEVEL=${1:-paper}
cargo build --release -q -p solve -p assemble
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
show() {
  python3 - "$1" "$2" <<'PY'
import json, sys
r = json.load(open(sys.argv[2] + "/report.json"))
s = r["seconds"]; sp = r["spectra"]
tot = s["total_so_far"]; spec = s["spectra"]
fin = sp.get("final") or {}
reg = fin.get("region") or {}
gaps = fin.get("gaps")
cover = "" if gaps is None else f" omega_max={reg.get('omega_max', 20.0):.1f} gaps={len(gaps)}"
verdict = r.get("closed_loop_verdict", {True: "stable", False: "unstable", None: "?"}[r["closed_loop_stable"]])
print(f"{sys.argv[1]:<34} total={tot:6.2f}s newton={s['newton']:6.2f}s spectra={spec:6.2f}s "
      f"({100*spec/tot:4.1f} % of total) initial={r['initial_feedback']['source']:<9} "
      f"spectra: #fact={sp['stats']['factorizations_real']}+{sp['stats']['factorizations_complex']}c "
      f"#solves={sp['stats']['solves']} verdict={verdict}{cover} peak={r['peak_memory_bytes']/2**20:.0f}MiB")
PY
}
. scripts/bench_lib.sh
S=./target/release/solve
if [ -f ../shared/data/nse-cylinder-lvl1/re300_A.mtx ]; then
  b=matrices/nse-re300
  $S $b --out "$out/a" --quiet && show "re300 from Feed0 (default run)" "$out/a"
  if [ -n "${OLD_SOLVE:-}" ]; then
    "$OLD_SOLVE" $b --out "$out/old-a" --quiet && show "  before: $OLD_SOLVE" "$out/old-a"
  fi
  $S $b --out "$out/a0" --quiet --no-spectra && show "re300 from Feed0, --no-spectra" "$out/a0"
  ratio "with / without spectra" "$out/a" "$out/a0"
  $S $b --out "$out/b" --quiet --no-k0 && show "re300 no K0 (Bernoulli)" "$out/b"
  ratio "Bernoulli start / Feed0 without spectra" "$out/b" "$out/a0"
  $S $b --out "$out/c" --quiet --equation filter && show "re300 filter, no L0 (Bernoulli)" "$out/c"
  $S spectrum $b --out "$out/s" -q > /dev/null && python3 -c "import json; r=json.load(open('$out/s/spectrum.json')); print('re300 solve spectrum (open loop)   ', r['unstable'], 'counts', r['counts']['factorizations_complex'], 'complex factorizations')"
else
  echo "NOTICE: ../shared/data absent: skipping the Re 300 runs"
fi
./target/release/assemble --level "$LEVEL" --re 10 --sc 10 --out "$out/reactor" -q
$S "$out/reactor" --out "$out/e" --quiet && show "reactor $LEVEL Set V (default run)" "$out/e"
if [ -n "${OLD_SOLVE:-}" ]; then
  "$OLD_SOLVE" "$out/reactor" --out "$out/old-e" --quiet && show "  before: $OLD_SOLVE" "$out/old-e"
fi
$S "$out/reactor" --out "$out/e0" --quiet --no-spectra && show "reactor $LEVEL Set V, --no-spectra" "$out/e0"
ratio "with / without spectra" "$out/e" "$out/e0"
$S "$out/reactor" --out "$out/e1" --quiet --lanes 1 && show "reactor $LEVEL Set V, --lanes 1" "$out/e1"
ratio "one lane / two lanes" "$out/e1" "$out/e"
python3 - "$out/e" "$out/e1" <<'PY'
import json, sys
two, one = (json.load(open(d + "/report.json"))["seconds"]["spectra"] for d in sys.argv[1:])
print(f"  ratio spectra, one lane / two lanes: {one / two:.2f}")
PY
