#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# `afford hand` (docs/cli.md): the pre-shapes of both hands and templates as
# PNG and PLY; the first successful candidate of a built-in object, which
# is the row `afford simulate` wrote for it; a grasp CSV row simulated again
# to its own label (a held one and a rejected one); and the errors, each
# with its exit status and message, nothing written.
#
#   cli_hand_picture.sh AFFORD WORK
set -uo pipefail
# shellcheck source=cli_test_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/cli_test_lib.sh"
# picture(STEM): STEM.png is a PNG, STEM.ply a PLY with vertices.
picture() {
  [ "$(head -c 8 "$1.png" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] ||
    fail "$1.png: not a PNG"
  [ "$(head -n 1 "$1.ply")" = ply ] || fail "$1.ply: not a PLY"
  local n
  n=$(head -c 400 "$1.ply" | tr -d '\0' | grep -a -m1 '^element vertex ' | cut -d' ' -f3)
  [ "${n:-0}" -gt 0 ] || fail "$1.ply: no vertices"
  echo "ok: $1.{png,ply} ($n vertices)"
}

expect 0 "usage: afford hand" help hand
expect 0 "usage: afford hand" hand --help

# The open hands alone: both hands, both templates.
for hand in sdh2 parallel; do
  expect 0 "hand=$hand template=Top preshape=pre/${hand}_Top_preshape.png" \
    hand --hand $hand --out pre
  for t in SidePinch Top; do picture "pre/${hand}_${t}_preshape"; done
done
expect 0 "template=SidePinch" hand --hand sdh2 --template SidePinch --size 200 --out pre1
[ "$(ls pre1)" = "sdh2_SidePinch_preshape.ply
sdh2_SidePinch_preshape.png" ] || fail "--template SidePinch wrote $(ls pre1)"

# The grasps of one box, then the first held Top grasp of that box: the
# very candidate (and verdict) of simulate's CSV.
expect 0 "hand=sdh2" simulate --hand sdh2 --set box --objects 1 --candidate-frames 1 \
  --threads 2 --no-cache --quiet --out box.csv
object=$(sed -n 2p box.csv | cut -d, -f1)
expect 0 "outcome=success" hand --hand sdh2 --object "$object" --set box --template Top \
  --candidate-frames 1 --out pics
picture "pics/sdh2_Top_${object}_open"
picture "pics/sdh2_Top_${object}_grasp"
k=$(grep -o 'candidate=[0-9]*' out.txt | cut -d= -f2)
row=$((k + 1))
sed -n "$((row + 1))p" box.csv | grep -q "^$object,Top,.*,success," ||
  fail "candidate $k is not a held Top row of box.csv"
echo "ok: candidate $k is row $row of box.csv, a held Top grasp"

# Rows simulated again: a held one and the first rejected one, each its label.
expect 0 "row=$row outcome=success .* label=success label_reproduced=yes" \
  hand --grasps box.csv --row $row --out pics
picture "pics/sdh2_Top_${object}_row${row}_grasp"
bad=$(awk -F, 'NR > 1 && $10 != "success" { print NR - 1; exit }' box.csv)
[ -n "$bad" ] || fail "box.csv has no rejected row"
expect 0 "row=$bad .* label_reproduced=yes" hand --grasps box.csv --row "$bad" --out pics
# RFC 4180 quoting: a quoted object name reads as the name (no meta file:
# the hand is --hand's).
{ head -1 box.csv && sed -n "$((row + 1))p" box.csv | sed 's/^\([^,]*\),/"\1",/'; } >quoted.csv
grep -q '^"' quoted.csv || fail "quoted.csv has no quoted field"
expect 0 "object=$object row=1 outcome=success .* label_reproduced=yes" \
  hand --hand sdh2 --grasps quoted.csv --row 1 --out pics

# A user mesh far from the origin (simulate centres it, its rows are in the
# mesh's own frame): --mesh with --grasps draws its rows to their labels.
"$afford" objects --set box --out meshes >/dev/null || fail "objects failed"
awk '$1 == "v" { print "v", $2 + 0.31, $3 - 0.21, $4 + 0.15; next } { print }' \
  "meshes/$object.obj" >moved.obj
expect 0 "hand=sdh2" simulate --hand sdh2 --mesh moved.obj --candidate-frames 1 --threads 2 \
  --no-cache --quiet --out moved.csv
for outcome in success collision; do
  r=$(awk -F, -v o=$outcome 'NR > 1 && $10 == o { print NR - 1; exit }' moved.csv)
  [ -n "$r" ] || fail "moved.csv has no $outcome row"
  expect 0 "object=moved row=$r outcome=$outcome .* label_reproduced=yes" \
    hand --grasps moved.csv --row "$r" --mesh moved.obj --out moved
  t=$(sed -n "$((r + 1))p" moved.csv | cut -d, -f2)
  picture "moved/sdh2_${t}_moved_row${r}_grasp"
done

# The parallel jaw on the same box (its SidePinch, 3 cm open, holds none of
# this frame's candidates on the cube: exit 1, no SidePinch pictures).
expect 0 "hand=parallel template=Top object=$object .*outcome=success" \
  hand --object "$object" --set box --template Top --candidate-frames 1 --out jaw
picture "jaw/parallel_Top_${object}_open"
picture "jaw/parallel_Top_${object}_grasp"
expect 1 "none of the 32 SidePinch candidates of $object held with the hand 'parallel'" \
  hand --object "$object" --set box --template SidePinch --candidate-frames 1 --out jaw
[ ! -e "jaw/parallel_SidePinch_${object}_grasp.png" ] || fail "a SidePinch picture was written"

# Errors: exit status and message, nothing written.
expect 2 "'nosuch' is no built-in object" hand --object nosuch --out err
expect 2 "--row 9999: box.csv has 64 rows (--row 1..64)" hand --grasps box.csv --row 9999 --out err
head -1 box.csv | sed 's/qw/w/' >nocol.csv && sed -n 2p box.csv >>nocol.csv
expect 2 "nocol.csv has no column 'qw'" hand --grasps nocol.csv --row 1 --out err
expect 2 "--out 'box.csv' is the input 'box.csv'" hand --grasps box.csv --row 1 --out box.csv
expect 2 "says its grasps are of the hand 'sdh2'" hand --hand parallel --grasps box.csv --row 1 \
  --out err
expect 2 "--template: expected SidePinch, Top or all" hand --template Side --out err
expect 2 "--grasps and --row go together" hand --grasps box.csv --out err
expect 1 "missing.obj" hand --mesh missing.obj --out err
[ ! -e err ] || fail "an error wrote err/"
[ -s box.csv ] || fail "box.csv was overwritten"
echo "cli_hand_picture: all passed"
