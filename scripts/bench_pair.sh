#!/usr/bin/env bash
# Alternating runs of two `solve` binaries on one bundle, for "before and
# after" on a noisy machine: per run the wall time, the peak resident set,
# the page faults, system and user time (`/usr/bin/time -v`), the phases of
# report.json (spectra, factorizations, solves, total), the factorization
# counts, RADI's steps and the verdict. Where the machine's speed changes
# between runs (user time of the same binary differing by more than the
# change under test), compare the counts, the page faults and the system
# time, not the wall times.
# Usage: scripts/bench_pair.sh OLD_SOLVE NEW_SOLVE BUNDLE [PAIRS] [-- SOLVE OPTIONS]
set -euo pipefail
if [ $# -lt 3 ]; then
  echo "usage: $0 OLD_SOLVE NEW_SOLVE BUNDLE [PAIRS] [-- SOLVE OPTIONS]" >&2
  exit 2
fi
old=$1 new=$2 bundle=$3
shift 3
pairs=2
if [ $# -gt 0 ] && [ "$1" != "--" ]; then pairs=$1; shift; fi
case $pairs in
  ''|*[!0-9]*|0) echo "$0: PAIRS must be a positive whole number, not '$pairs'" >&2; exit 2 ;;
esac
[ $# -gt 0 ] && [ "$1" = "--" ] && shift
[ -x /usr/bin/time ] || { echo "$0: needs /usr/bin/time (Debian: apt-get install time)" >&2; exit 2; }
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for i in $(seq "$pairs"); do
  for which in old new; do
    bin=$old; [ "$which" = new ] && bin=$new
    if ! /usr/bin/time -v "$bin" "$bundle" --out "$out/$which" --quiet "$@" 2> "$out/time"; then
      # the solve's own one-line error, without time's report
      grep -v -e '^	' -e '^Command exited' "$out/time" >&2
      echo "$0: $which run ($bin) failed" >&2
      exit 1
    fi
    python3 - "$which" "$out/$which/report.json" "$out/time" <<'PY'
import json, re, sys
which, report, timing = sys.argv[1:4]
r = json.load(open(report)); t = open(timing).read()
get = lambda pat: re.search(pat, t).group(1)
peak = int(get(r"Maximum resident set size \(kbytes\): (\d+)")) * 1024 / 1e9
wall = get(r"Elapsed.*: (\S+)"); faults = int(get(r"Minor.*: (\d+)"))
system = get(r"System time .*: (\S+)"); user = get(r"User time .*: (\S+)")
s = r["seconds"]; c = r["counts"]
steps = len(r.get("radi_steps") or []); verdict = r.get("closed_loop_verdict")
print(f"{which:>3}: wall {wall}, peak {peak:.2f} GB, page faults {faults:,}, "
      f"system {system} s, user {user} s; spectra {s['spectra']:.1f} s, "
      f"factorizations {s['factorizations']:.1f} s ({c['factorizations_real']} + "
      f"{c['factorizations_complex']}), solves {s['solves']:.1f} s, total {s['total']:.1f} s; "
      f"RADI steps {steps}, verdict {verdict}")
PY
  done
done
