#!/usr/bin/env bash
# Fuzz the Matrix Market reader for SECONDS (default 60) with cargo-fuzz
# (libFuzzer). Seeds: the bad-file corpus under tests/bad_mtx and the external
# data headers. Exits non-zero on a finding (artifacts in fuzz/artifacts/).
# The stable toolchain is enough: RUSTC_BOOTSTRAP enables the sanitizer flags.
set -euo pipefail
cd "$(dirname "$0")/.."
SECONDS_TO_RUN=${1:-60}
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
mkdir -p fuzz/corpus/mtx_parse
cp tests/bad_mtx/*.mtx fuzz/corpus/mtx_parse/ 2>/dev/null || true
for f in ../shared/data/nse-cylinder-lvl1/re100_B.mtx ../shared/data/nse-cylinder-lvl1/re100_G.mtx; do
  [ -f "$f" ] && head -c 4000 "$f" > "fuzz/corpus/mtx_parse/$(basename "$f")"
done
printf '%%%%MatrixMarket matrix coordinate real symmetric\n3 3 2\n1 1 1\n3 2 -2.5e-3\n' > fuzz/corpus/mtx_parse/good_sym.mtx
printf '%%%%MatrixMarket matrix array real general\n2 1\n1\n2\n' > fuzz/corpus/mtx_parse/good_array.mtx
cd fuzz
RUSTC_BOOTSTRAP=1 cargo fuzz run mtx_parse -- -max_total_time="$SECONDS_TO_RUN" -max_len=4096
