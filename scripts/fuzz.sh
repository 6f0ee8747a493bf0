#!/usr/bin/env bash
# Fuzz for SECONDS (default 60) per target with cargo-fuzz (libFuzzer):
#   mtx_parse    the Matrix Market reader on raw bytes (seeds: tests/bad_mtx,
#                the external data headers, two good files);
#   bundle_load  structure-aware: a small valid bundle with one matrix file
#                generated (headers, size lines from exact to absurd, entries)
#                and a generated manifest; Bundle::load must neither panic
#                nor allocate more than 2 GiB (libFuzzer's -malloc_limit_mb).
# Prints inputs per second and the corpus size each target ends with; exits
# non-zero on a finding (artifacts in fuzz/artifacts/). The stable toolchain
# is enough: RUSTC_BOOTSTRAP enables the sanitizer flags.
# Usage: scripts/fuzz.sh [SECONDS] [TARGET]
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_TO_RUN=${1:-60}
ONLY=${2:-}
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
mkdir -p fuzz/corpus/mtx_parse fuzz/corpus/bundle_load
cp tests/bad_mtx/*.mtx fuzz/corpus/mtx_parse/ 2>/dev/null || true
for f in ../shared/data/nse-cylinder-lvl1/re100_B.mtx ../shared/data/nse-cylinder-lvl1/re100_G.mtx; do
  [ -f "$f" ] && head -c 4000 "$f" > "fuzz/corpus/mtx_parse/$(basename "$f")"
done
printf '%%%%MatrixMarket matrix coordinate real symmetric\n3 3 2\n1 1 1\n3 2 -2.5e-3\n' > fuzz/corpus/mtx_parse/good_sym.mtx
printf '%%%%MatrixMarket matrix array real general\n2 1\n1\n2\n' > fuzz/corpus/mtx_parse/good_array.mtx
cd fuzz
for target in mtx_parse bundle_load; do
  [ -n "$ONLY" ] && [ "$ONLY" != "$target" ] && continue
  log=$(mktemp)
  status=0
  RUSTC_BOOTSTRAP=1 cargo fuzz run "$target" -- -max_total_time="$SECONDS_TO_RUN" \
    -max_len=4096 -malloc_limit_mb=2048 -rss_limit_mb=4096 > "$log" 2>&1 || status=$?
  stats=$(grep -E "^#[0-9]+" "$log" | tail -1 || true)
  runs=$(echo "$stats" | sed -nE 's/^#([0-9]+).*/\1/p')
  eps=$(echo "$stats" | sed -nE 's/.*exec\/s: ([0-9]+).*/\1/p')
  echo "$target: ${runs:-?} inputs in ${SECONDS_TO_RUN} s (${eps:-?} exec/s), corpus $(ls corpus/$target | wc -l) files"
  if [ "$status" -ne 0 ]; then
    tail -30 "$log"
    echo "$target: finding (exit $status), see fuzz/artifacts/$target"
    rm -f "$log"
    exit 1
  fi
  rm -f "$log"
done
