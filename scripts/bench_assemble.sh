#!/usr/bin/env bash
# Benchmark of `assemble`: time by phase (mesh, steady Newton, linearization,
# writing) and peak memory per level, Set V (Re = 10, Sc = 10).
# Usage: scripts/bench_assemble.sh [LEVEL ...]   (default: coarse .. fine)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p assemble
bin=target/release/assemble
levels=("$@")
[ ${#levels[@]} -eq 0 ] && levels=(coarse tiny small medium paper fine)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
printf "%-8s %8s %7s %7s %6s %8s %8s %8s %8s %8s %8s\n" level nv np nc newton mesh_s steady_s linear_s write_s total_s peakMiB
for l in "${levels[@]}"; do
  start=$(date +%s.%N)
  $bin --level "$l" --re 10 --sc 10 --out "$tmp/$l" --quiet
  end=$(date +%s.%N)
  python3 - "$l" "$tmp/$l/problem.json" "$start" "$end" <<'PY'
import json, sys
l, f, s, e = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
j = json.load(open(f)); t = j["timing_s"]
print(f"{l:<8} {j['nv']:8d} {j['np']:7d} {j['nc']:7d} {len(j['steady']['newton']):6d} {t['mesh']:8.3f} {t['steady']:8.2f} "
      f"{t['linearization']:8.2f} {t['writing']:8.2f} {e - s:8.2f} {j['peak_rss_bytes']/2**20:8.0f}")
PY
  rm -rf "$tmp/$l"
done
