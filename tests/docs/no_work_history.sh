#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The repository describes the software, not how it was made: no rounds of
# work by ordinal ("the ninth ...", "seventh session"), no "session", "the
# lead", "helpers", "issue N", and no citation of a design document outside
# the repository ("DESIGN.md": cite docs/architecture.md instead). Changes
# over time belong in CHANGELOG.md, by version.
#
#   no_work_history.sh            every tracked file of the repository
#                                 (CHANGELOG.md and this script excepted)
#   no_work_history.sh FILE...    those files only (e.g. a generated REPORT.md)
#
# Prints file:line: text for each hit; exits 1 if there is any, 0 if none.
set -euo pipefail

ord='fourth|fifth|sixth|seventh|eighth|ninth|tenth|eleventh|twelfth'
# Words after "the fourth" etc. that make it an ordinary ordinal.
ordinary='column|row|field|digit|decimal|moment|index|argument|element|entry|line|value|component|camera|sensor|bit|byte|order|power|root|axis|point|object|candidate|corner|face|edge'
patterns=(
  '(?<!MPI )\bsessions?\b'                                    # "the ninth session"
  '\bthe lead\b|\blead'"'"'s\b|\(lead[,)]'                      # "the lead's runs"
  '\bhelpers\b|\bhelper'"'"'s\b|\bthe helpers?\b'               # "the helpers' runs"
  '\bissues? #?[0-9]+'                                          # "issue 13 item 8"
  "\\b(first|second|third|$ord)[ -](sessions?|helpers?|engineers?)\\b"
  "\\b(second|third|$ord)[ -]pass(es)?\\b"                     # "the fourth pass"
  "\\bthe ($ord)\\b(?![ -]($ordinary)s?\\b)"                    # "appended in the ninth"
  "\\b($ord)'s\\b"                                              # "the seventh's full run"
  '(?-i:\bDESIGN(\.md\b|:))'
)
regex=$(IFS='|'; echo "${patterns[*]}")

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)
self=tests/docs/no_work_history.sh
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
    [[ $f == CHANGELOG.md || $f == "$self" ]] && continue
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
  echo "no_work_history: $hits line(s) narrate the work or cite DESIGN.md (see CHANGELOG.md for history, docs/architecture.md for the design)" >&2
  exit 1
fi
echo "no_work_history: ${#files[@]} file(s), no hits"
