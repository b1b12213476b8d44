#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The afford binary's exit status for what must be refused before any work
# (docs/cli.md, Conventions): an output that is an input (exit 2, the input
# intact, both paths named), a flag given twice and an empty path (exit 2,
# nothing written); and relative output folders made as mkdir -p makes
# them (exit 0, from a folder where none of the path exists yet); the frame
# flags (--test-frames, --candidate-frames, --train-frames).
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

# The frame flags: --test-frames and its synonym --candidate-frames name one
# setting (refused with two values); --train-frames in range; a tiny learn
# with training frames apart from the test frames gives the same database
# on 1 and 2 threads, and says its training frames.
expect 2 "--test-frames and --candidate-frames name one setting" learn --set box \
  --relation U2 --sigma 5 --db f.afdb --test-frames 4 --candidate-frames 5 --no-cache
expect 2 "--test-frames and --candidate-frames name one setting" reproduce --out r --quick \
  --test-frames 3 --candidate-frames 4 --no-cache
expect 2 "--train-frames must be in" reproduce --out r --quick --train-frames -1 --no-cache
[ ! -e f.afdb ] && [ ! -e r ] || fail "a refused run wrote an output"
tiny=(learn --set box --objects 2 --relation U2 --sigma 5 --no-choice --choose-selection
  --particles 400 --voting-particles 4 --test-frames 2 --candidate-frames 2 --train-frames 3
  --no-cache --quiet)
expect 0 "train_frames=3 train_candidates=" "${tiny[@]}" --threads 1 --db f1.afdb
expect 0 "train_frames=3 train_candidates=" "${tiny[@]}" --threads 2 --db f2.afdb
cmp f1.afdb f2.afdb || fail "learn --train-frames: the database differs on 1 and 2 threads"
grep -aq "train_frames=3 test_frames=2" f1.afdb || fail "the database does not record its frames"
expect 2 "--test-frames and --candidate-frames name one setting" evaluate --db f1.afdb \
  --set box --out ev --test-frames 3 --candidate-frames 4 --no-cache
expect 2 "--test-frames and --candidate-frames name one setting" predict --db f1.afdb \
  --mesh m.obj --out p.ply --test-frames 3 --candidate-frames 4
[ ! -e ev ] && [ ! -e p.ply ] || fail "a refused evaluate or predict wrote an output"

# Relative output folders of any depth (the README's results/quick).
expect 0 "objects=19" objects --set box --out results/quick/objects
[ -f results/quick/objects/manifest.csv ] || fail "no manifest.csv"
touch afile
expect 1 "'afile' is a file, not a directory" objects --set box --out afile/sub
echo "cli_exit_codes: all passed"
