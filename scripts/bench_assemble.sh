#!/usr/bin/env bash
# Benchmark of `assemble`: time by phase (steady Newton, linearization,
# writing) and peak memory per level, Set V (Re = 10, Sc = 10); prints the
# table of docs/benchmarks.md ("Assembly") as it stands there, with the date
# and the commit it was measured on.
# Usage: scripts/bench_assemble.sh [LEVEL ...]   (default: tiny medium paper fine finer)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p assemble
bin=target/release/assemble
levels=("$@")
[ ${#levels[@]} -eq 0 ] && levels=(tiny medium paper fine finer)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
echo "Measured $(date -u +%F) on commit $(git rev-parse --short HEAD) (\`scripts/bench_assemble.sh\`, Set V, one run):"
echo
echo "| level | nv | np | nc | steady s | linearization s | writing s | total s | peak MiB |"
echo "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"
for l in "${levels[@]}"; do
  start=$(date +%s.%N)
  $bin --level "$l" --re 10 --sc 10 --out "$tmp/$l" --quiet
  end=$(date +%s.%N)
  python3 - "$l" "$tmp/$l/problem.json" "$start" "$end" <<'PY'
import json, sys
l, f, s, e = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
j = json.load(open(f)); t = j["timing_s"]
n = lambda v: f"{v:,}".replace(",", " ")
sec = lambda v: f"{v:.2f}" if v < 10 else f"{v:.1f}" if v < 100 else f"{v:.0f}"
print(f"| {l} | {n(j['nv'])} | {n(j['np'])} | {n(j['nc'])} | {sec(t['steady'])} | {sec(t['linearization'])} | "
      f"{sec(t['writing'])} | {sec(e - s)} | {n(round(j['peak_rss_bytes'] / 2**20))} |")
PY
  rm -rf "$tmp/$l"
done
