#!/usr/bin/env bash
# Benchmark of the reactor meshes: time and peak memory to build and write each
# level, and the bandwidth with and without reverse Cuthill-McKee numbering.
# Usage: scripts/bench_mesh.sh [LEVEL ...]   (default: all levels)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p assemble
bin=target/release/assemble
levels=("$@")
[ ${#levels[@]} -eq 0 ] && levels=(coarse tiny small medium paper fine finer finest)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
printf "%-8s %9s %9s %9s %8s %8s %8s %9s %10s\n" level vertices triangles nv build_s write_s peakMiB bw_rcm bw_bisect
for l in "${levels[@]}"; do
  a=$($bin mesh --level "$l" --out "$tmp/m.msh" --json)
  b=$($bin mesh --level "$l" --no-renumber --json)
  python3 - "$l" "$a" "$b" <<'PY'
import json, sys
l, a, b = sys.argv[1], json.loads(sys.argv[2]), json.loads(sys.argv[3])
c = a["counts"]
print(f"{l:<8} {c['vertices']:9d} {c['triangles']:9d} {c['nv']:9d} {a['time_build_s']:8.3f} {a['time_write_s']:8.3f} "
      f"{a['peak_rss_bytes']/2**20:8.1f} {a['bandwidth']:9d} {b['bandwidth']:10d}")
PY
done
