#!/usr/bin/env bash
# check_headers.sh: every public header (include/afford/**.hpp) and every
# example-layer header (examples/**.hpp) must compile on its own, as the only
# include of a translation unit.  Usage: bash cmake/check_headers.sh [jobs]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
jobs=${1:-$(nproc)}
export AFFORD_HDR_CXX=${CXX:-g++}
export AFFORD_HDR_ROOT=$PWD
check_one() {
  local log
  log=$(printf '#include "%s/%s"\n' "$AFFORD_HDR_ROOT" "$1" |
    "$AFFORD_HDR_CXX" -std=c++20 -fsyntax-only -Wall -Wextra -Wpedantic -Werror -Wno-restrict \
      -I"$AFFORD_HDR_ROOT/include" -I"$AFFORD_HDR_ROOT/examples" -isystem /usr/include/eigen3 \
      -x c++ - 2>&1) || { printf 'NOT SELF-CONTAINED: %s\n%s\n' "$1" "$log"; return 1; }
}
export -f check_one
mapfile -t headers < <(find include examples -name '*.hpp' | sort)
printf '%s\n' "${headers[@]}" | xargs -P "$jobs" -I{} bash -c 'check_one "$@"' _ {}
echo "headers self-contained: ${#headers[@]}"
