#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The afford binary's exit status for what must be refused before any work
# (docs/cli.md, Conventions): an output that is an input (exit 2, the input
# intact, both paths named), a flag given twice and an empty path (exit 2,
# nothing written); and relative output folders made as mkdir -p makes
# them (exit 0, from a folder where none of the path exists yet).
#
#   cli_exit_codes.sh AFFORD WORK
set -uo pipefail
expect_timeout=60
# shellcheck source=cli_test_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/cli_test_lib.sh"

"$afford" objects --set box --out meshes >/dev/null || fail "objects failed"
mug=meshes/carton_0.obj
sum=$(cksum <"$mug")
intact() { [ "$(cksum <"$mug")" = "$sum" ] || fail "$mug was changed"; }

# The overwrite cases: learn's database and particle dump, simulate's CSV.
expect 2 "'$mug' is the input" learn --meshes meshes --relation U2 --sigma 5 --db "$mug" --no-cache
intact
expect 2 "is the input" learn --meshes meshes --relation U2 --sigma 5 --db x.afdb \
  --dump-particles "$mug" --no-cache
intact
expect 2 "'$mug' is the input" simulate --meshes meshes --out "$mug" --no-cache
intact
ln -s "$mug" link.obj
expect 2 "'link.obj' is the input '.*carton_0.obj'" simulate --mesh "$mug" --out link.obj --no-cache
intact

# A repeated flag and an empty path: usage errors, nothing written.
expect 2 "--set is given twice" simulate --set box --set open --out s.csv --no-cache
expect 2 "--out needs a value, got an empty one" simulate --set box --out "" --no-cache
[ ! -e s.csv ] || fail "s.csv was written"

# Relative output folders of any depth (the README's results/quick).
expect 0 "objects=17" objects --set box --out results/quick/objects
[ -f results/quick/objects/manifest.csv ] || fail "no manifest.csv"
touch afile
expect 1 "'afile' is a file, not a directory" objects --set box --out afile/sub
echo "cli_exit_codes: all passed"
