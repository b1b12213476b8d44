#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The repository describes the software, not how it was made: no rounds of
# work counted by ordinal, no mention of the people or tools that did the
# work, no issue numbers, and no citation of a design document outside the
# repository (cite docs/architecture.md instead). Changes over time belong
# in CHANGELOG.md, by version. Each pattern spells its word with one letter
# in brackets, so that this file passes its own check.
#
#   no_work_history.sh            every tracked file of the repository
#                                 (CHANGELOG.md excepted)
#   no_work_history.sh FILE...    those files only (e.g. a generated REPORT.md)
#
# Prints file:line: text for each hit; exits 1 if there is any, 0 if none.
set -euo pipefail

ord='fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|twelfth'
# Words that, after an ordinal, make it an ordinary one (a column, a row, ...).
ordinary='column|row|field|digit|decimal|moment|index|argument|element|entry|line|value|component|camera|sensor|bit|byte|order|power|root|axis|point|object|candidate|corner|face|edge'
patterns=(
  '(?<!MPI )\bse[s]sions?\b'                                  # a period of work
  '\bthe l[e]ad\b|\bl[e]ad'"'"'s\b|\(l[e]ad[,)]'                # who directed it
  '\bh[e]lpers\b|\bh[e]lper'"'"'s\b|\bthe h[e]lpers?\b'         # who assisted
  '\bi[s]sues? #?[0-9]+'                                       # a tracker's number
  "\\b(first|second|third|$ord)[ -](se[s]sions?|h[e]lpers?|engineers?)\\b"
  "\\b(second|third|$ord)[ -]pa[s]s(es)?\\b"                  # a round, by ordinal
  "\\bthe ($ord)\\b(?![ -]($ordinary)s?\\b)"                 # a round, by ordinal
  "\\b($ord)'s\\b"                                           # a round's result
  '(?-i:\bDESI[G]N(\.md\b|:))'                                # the outside design document
)
regex=$(IFS='|'; echo "${patterns[*]}")

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
files=()
if (($#)); then
  files=("$@")
else
  cd "$root"
  if git rev-parse --is-inside-work-tree >/dev/null 2>&1; then
    mapfile -t files < <(git ls-files)
  else  # a source tarball: every file but the build trees
    mapfile -t files < <(find . -type f -not -path './build*' -not -path './.git/*' | sed 's|^\./||')
  fi
  kept=()
  for f in "${files[@]}"; do
    [[ $f == CHANGELOG.md ]] && continue
    [[ -f $f ]] && kept+=("$f")
  done
  files=("${kept[@]}")
fi

hits=0
for f in "${files[@]}"; do
  if [[ ! -r $f ]]; then
    echo "no_work_history: cannot read $f" >&2
    exit 2
  fi
  grep -I -q . "$f" 2>/dev/null || continue  # binary or empty
  while IFS= read -r line; do
    echo "$f:$line"
    hits=$((hits + 1))
  done < <(grep -I -n -i -P -- "$regex" "$f" || true)
done
if ((hits)); then
  echo "no_work_history: $hits line(s) narrate the work or cite a design document outside the repository (see CHANGELOG.md for history, docs/architecture.md for the design)" >&2
  exit 1
fi
echo "no_work_history: ${#files[@]} file(s), no hits"
