#!/bin/bash
# Builds the libFuzzer target for the ActionPerceptionDB loader with clang++
# (ASan + UBSan) and runs it for SECONDS (default 60). Usage, from anywhere:
#   tests/fuzz/run_fuzz.sh 60
# Exit status 0 when no crash was found. Artifacts go to build-fuzz/.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
SECONDS_TO_RUN=${1:-60}
OUT="$ROOT/build-fuzz"
mkdir -p "$OUT/corpus"
CXX=${FUZZ_CXX:-clang++}
"$CXX" -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I "$ROOT/include" -isystem /usr/include/eigen3 \
  "$ROOT/tests/fuzz/fuzz_db_loader.cpp" -o "$OUT/fuzz_db_loader"
cd "$OUT"
./fuzz_db_loader -max_total_time="$SECONDS_TO_RUN" -rss_limit_mb=2048 -timeout=10 \
  -print_final_stats=1 corpus
