# SPDX-License-Identifier: MIT
# Shared by the CLI's shell tests (tests/e2e/cli_*.sh), sourced after
# `set -uo pipefail` with the test's arguments AFFORD WORK: makes WORK empty
# and enters it, and defines fail() and expect(). expect() gives each
# command $expect_timeout seconds (default 300).
afford=$1 work=$2
rm -rf "$work" && mkdir -p "$work" && cd "$work" || exit 1
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
# expect(RC, PATTERN, ARGS...): `afford ARGS` exits RC and says PATTERN.
expect() {
  local want=$1 pattern=$2
  shift 2
  timeout "${expect_timeout:-300}" "$afford" "$@" >out.txt 2>&1
  local rc=$?
  [ "$rc" -eq "$want" ] || { cat out.txt; fail "afford $*: exit $rc, expected $want"; }
  grep -q -- "$pattern" out.txt || { cat out.txt; fail "afford $*: no '$pattern'"; }
  echo "ok: exit $rc: afford $*"
}
