#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# `--hand` on learn, predict and evaluate (docs/cli.md): a database records
# the hand it was learned for; predict and evaluate refuse a database of
# another hand (exit 2, both hands named, nothing written); evaluate's
# summary.csv ends with the hand column and REPORT.md names the hand; an
# unknown hand is a usage error.
#
#   cli_hand.sh AFFORD WORK
set -uo pipefail
# shellcheck source=cli_test_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/cli_test_lib.sh"
small=(--objects 2 --relation U2 --sigma 5 --particles 400 --candidate-frames 2 --threads 2
  --no-cache --quiet --no-choice)

expect 2 "--hand: expected parallel or sdh2" learn --set box --db x.afdb --hand sdh3 "${small[@]}"
[ ! -e x.afdb ] || fail "x.afdb was written"
expect 0 "hand=sdh2" learn --set box --db sdh2.afdb --hand sdh2 "${small[@]}"
expect 0 "" learn --set box --db jaw.afdb "${small[@]}"
grep -q "hand=" out.txt && fail "learn's line for the parallel jaw names a hand"

"$afford" objects --set round --out meshes >/dev/null || fail "objects failed"
mkdir -p one && cp meshes/can_0.obj one/ || fail "no can_0.obj"
eval_flags=(--meshes one --candidate-frames 2 --threads 2 --no-cache --quiet)

# A database of another hand: refused before any work, both hands named.
expect 2 "learned for the hand 'sdh2', but this run uses the hand 'parallel'" \
  evaluate --db sdh2.afdb --out ev_bad "${eval_flags[@]}"
[ ! -e ev_bad/summary.csv ] || fail "ev_bad/summary.csv was written"
expect 2 "learned for the hand 'parallel', but this run uses the hand 'sdh2'" \
  evaluate --db jaw.afdb --hand sdh2 --out ev_bad "${eval_flags[@]}"
expect 2 "learned for the hand 'sdh2', but this run uses the hand 'parallel'" \
  predict --db sdh2.afdb --mesh one/can_0.obj --out bad.ply --candidate-frames 2
[ ! -e bad.ply ] || fail "bad.ply was written"
expect 2 "learned for the hand 'parallel', but this run uses the hand 'sdh2'" \
  predict --db jaw.afdb --hand sdh2 --mesh one/can_0.obj --out bad.ply --candidate-frames 2

# The hand's own database: the hand in summary.csv's last column and REPORT.md.
expect 0 "hand=sdh2" evaluate --db sdh2.afdb --hand sdh2 --out ev_sdh2 "${eval_flags[@]}"
head -1 ev_sdh2/summary.csv | grep -q ",hand$" || fail "summary.csv: no hand column at the end"
[ "$(tail -n +2 ev_sdh2/summary.csv | grep -vc ',sdh2$')" -eq 0 ] || fail "a row without sdh2"
grep -q "SDH-2" ev_sdh2/REPORT.md || fail "REPORT.md does not name the SDH-2"
expect 0 "" evaluate --db jaw.afdb --out ev_jaw "${eval_flags[@]}"
[ "$(tail -n +2 ev_jaw/summary.csv | grep -vc ',parallel$')" -eq 0 ] || fail "a row without parallel"
expect 0 "" predict --db sdh2.afdb --hand sdh2 --mesh one/can_0.obj --out p.ply \
  --csv p.csv --candidate-frames 2
[ -s p.csv ] || fail "predict --hand sdh2 wrote no CSV"
echo "cli_hand: all passed"
