#!/usr/bin/env bash
# check_headers.sh: every public header (include/afford/**.hpp) and every
# example-layer header (examples/**.hpp) must compile on its own, as the only
# include of a translation unit.  Usage: bash cmake/check_headers.sh [jobs]
# The compiler is $CXX, else clang++ when installed (its front end checks the
# heaviest headers in about half of g++'s time; the build itself checks g++'s
# warnings on every translation unit), else g++.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
jobs=${1:-$(nproc)}
if [[ -n ${CXX:-} ]]; then
  AFFORD_HDR_CXX=$CXX
elif command -v clang++ >/dev/null; then
  AFFORD_HDR_CXX=clang++
else
  AFFORD_HDR_CXX=g++
fi
# -Wrestrict is g++'s alone (GCC 12 reports it falsely inside libstdc++).
AFFORD_HDR_FLAGS="-std=c++20 -fsyntax-only -Wall -Wextra -Wpedantic -Werror"
[[ $("$AFFORD_HDR_CXX" --version) == *clang* ]] || AFFORD_HDR_FLAGS+=" -Wno-restrict"
export AFFORD_HDR_CXX AFFORD_HDR_FLAGS
export AFFORD_HDR_ROOT=$PWD
check_one() {
  local log
  # shellcheck disable=SC2086
  log=$(printf '#include "%s/%s"\n' "$AFFORD_HDR_ROOT" "$1" |
    "$AFFORD_HDR_CXX" $AFFORD_HDR_FLAGS \
      -I"$AFFORD_HDR_ROOT/include" -I"$AFFORD_HDR_ROOT/examples" -isystem /usr/include/eigen3 \
      -x c++ - 2>&1) || { printf 'NOT SELF-CONTAINED: %s\n%s\n' "$1" "$log"; return 1; }
}
export -f check_one
mapfile -t headers < <(find include examples -name '*.hpp' | sort)
printf '%s\n' "${headers[@]}" | xargs -P "$jobs" -I{} bash -c 'check_one "$@"' _ {}
echo "headers self-contained: ${#headers[@]} ($AFFORD_HDR_CXX)"
