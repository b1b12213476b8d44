#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Markdown tables from a run of `afford reproduce`, so that the tables in
# README.md and docs/results.md are generated from a run's summary.csv and
# cannot drift from it. Plain bash and awk.
#
#   results_tables.sh RUN [TABLE...]        print the tables (default: all)
#   results_tables.sh --update RUN FILE...  rewrite the generated blocks of FILEs
#   results_tables.sh --check RUN FILE...   exit 1 if a block differs from RUN
#   results_tables.sh --import OUT RUN      copy OUT's summary.csv into RUN and
#                                           record how OUT was made (RUN/run.txt)
#
# RUN is a folder holding summary.csv and either run.txt (written by
# --import) or the run's own REPORT.md, which names the command, the afford
# version and the seed. TABLE is one of
#   headline    everything chosen on training (the scorer included), learned
#               vs the rule, learning x rule, the template prior, random, the
#               ceiling and the paper, Avg-1 per set (README.md)
#   predictors  every predictor of summary.csv, per set
#   voting      the top point of every voting cell
#   direct      direct action proposition next to the paper's Table 1
#   source      the line naming the command and version that made RUN
# A generated block in a markdown file lies between
#   <!-- BEGIN results_tables.sh TABLE -->  and  <!-- END results_tables.sh -->
# (each on a line of its own; --update writes a blank line inside each).
# A BEGIN line may name its own run after TABLE, as a folder relative to the
# repository root (<!-- BEGIN results_tables.sh headline docs/results/full -->):
# that block comes from that run, whatever RUN --update or --check is given.
set -euo pipefail

die() {
  echo "results_tables.sh: $*" >&2
  exit 2
}

# The provenance of RUN as three lines: command, version, seed.
provenance() {
  local run=$1
  if [[ -f $run/run.txt ]]; then
    cat "$run/run.txt"
  elif [[ -f $run/REPORT.md ]]; then
    awk 'NR == 1 && /^# afford reproduce/ { sub(/^# /, ""); cmd = $0 }
         /^Generated .* by afford / {
           v = $0; sub(/.* by afford /, "", v); sub(/ .*/, "", v)
           s = $0; sub(/.*\(seed /, "", s); sub(/[,)].*/, "", s)
           print "command: " cmd; print "version: " v; print "seed: " s; exit }' "$run/REPORT.md"
  else
    die "$run has neither run.txt nor REPORT.md"
  fi
}

# Prints TABLE from RUN on stdout.
table() {
  local run=$1 name=$2
  local csv=$run/summary.csv
  [[ -f $csv ]] || die "no $csv"
  local prov
  prov=$(provenance "$run")
  awk -F, -v table="$name" -v prov="$prov" -f - "$csv" <<'AWK'
function num(x) { return (x == "nan" || x == "") ? "–" : sprintf("%.2f", x) }
function cov(c) { return (c == "nan" || c + 0 >= 0.995) ? "" : ", cov. " sprintf("%.2f", c) }
function field(row, name) { split(row, f, ","); return f[col[name]] }
function has(set, method) { return ((set, method) in row) }
function avg1(set, method) { return has(set, method) ? num(field(row[set, method], "top_avg1")) : "–" }
function with_cov(set, method) {
  if (!has(set, method)) return "–"
  return num(field(row[set, method], "top_avg1")) cov(field(row[set, method], "coverage_at_top"))
}
function header(first,    s, k) {
  s = "| " first " |"; for (k = 1; k <= nsets; ++k) s = s " " sets[k] " |"; print s
  s = "|---|"; for (k = 1; k <= nsets; ++k) s = s "---|"; print s
}
# One row of a per-set table: label, then for each set the method's Avg-1
# (with coverage below 1 and, if tag names a field, that field).
function line(label, method, tag,    s, k, v, r) {
  s = "| " label " |"
  for (k = 1; k <= nsets; ++k) {
    v = with_cov(sets[k], method)
    if (tag != "" && v != "–") { r = field(row[sets[k], method], tag); if (r != "" && r != "nan") v = v " (" r ")" }
    s = s " " v " |"
  }
  print s
}
function random_line(label,    s, k, m) {
  s = "| " label " |"
  for (k = 1; k <= nsets; ++k) {
    m = has(sets[k], "chosen") ? "chosen" : "rule_baseline"
    s = s " " (has(sets[k], m) ? num(field(row[sets[k], m], "random")) : "–") " |"
  }
  print s
}
function ceiling_line(label,    s, k, m) {
  s = "| " label " |"
  for (k = 1; k <= nsets; ++k) {
    m = has(sets[k], "chosen") ? "chosen" : "rule_baseline"
    s = s " " ((has(sets[k], m) && ("ceiling" in col)) ? num(field(row[sets[k], m], "ceiling")) : "–") " |"
  }
  print s
}
function best_line(label, with_cell,    s, k, v) {
  s = "| " label " |"
  for (k = 1; k <= nsets; ++k) {
    v = (sets[k] in best) ? num(best[sets[k]]) : "–"
    if (with_cell && (sets[k] in best)) v = v " (" bestcell[sets[k]] ")"
    s = s " " v " |"
  }
  print s
}
function paper_line(label,    s, k) {
  s = "| " label " |"
  for (k = 1; k <= nsets; ++k) s = s " " ((sets[k] in paper) ? paper[sets[k]] : "–") " |"
  print s
}
function source_line(    c, v, sd) {
  c = prov; sub(/^command: /, "", c); sub(/\n.*/, "", c)
  v = prov; sub(/.*version: /, "", v); sub(/\n.*/, "", v)
  sd = prov; sub(/.*seed: /, "", sd); sub(/\n.*/, "", sd)
  print "Avg-1 on the test folds of a 2-fold cross-validation, from the `summary.csv` of `" c \
        "` (afford " v ", seed " sd "), tabulated by `cmake/results_tables.sh`."
}
NR == 1 { for (k = 1; k <= NF; ++k) col[$k] = k; next }
{
  set = $col["set"]; m = $col["method"]
  if (!(set in seen)) { seen[set] = 1; order[++nseen] = set }
  if (m == "voting") {
    nvote[set]++; vote[set, nvote[set]] = $0
    if (!(set in best) || $col["top_avg1"] + 0 > best[set] + 0) {
      best[set] = $col["top_avg1"]; bestcell[set] = $col["relation"] " σ" $col["sigma"]
    }
  } else if (m == "direct") {
    ndirect[set]++; direct[set, ndirect[set]] = $0
  } else if (m == "template") {
    row[set, "template_" $col["relation"]] = $0
  } else if (m == "agnostic_relation" || m == "agnostic_relation_rank") {
    key = m "_" $col["relation"]; row[set, key] = $0
    if (!((m, $col["relation"]) in agrel)) { agrel[m, $col["relation"]] = 1; if (m == "agnostic_relation") agrels[++nagrel] = $col["relation"] }
  } else if (!has(set, m)) {
    row[set, m] = $0
  }
}
END {
  split("box round open", known, " ")
  for (k = 1; k <= 3; ++k) if (known[k] in seen) { sets[++nsets] = known[k]; done[known[k]] = 1 }
  for (k = 1; k <= nseen; ++k) if (!(order[k] in done)) sets[++nsets] = order[k]
  paper["box"] = "0.90"; paper["round"] = "0.80"; paper["open"] = "0.75"
  split("box U1 0.51|box U2 0.65|round U1 0.57|round U2 0.66|open U1 0.05|open U1_bhat 0.10|open U1_beta 0.44|open U2 0.12|open U2_bhat 0.14|open U2_beta 0.45", t1, "|")
  for (k in t1) { split(t1[k], p, " "); table1[p[1], p[2]] = p[3] }

  if (table == "headline") {
    header("Avg-1")
    line("**everything chosen on training, the scorer included** (scorer per split)", "chosen_scorer", "relation")
    line("learned, everything chosen on training", "chosen", "")
    line("geometric rule, τ chosen on training", "rule_baseline", "")
    line("geometric rule, rank chosen on training", "rule_baseline_rank", "")
    line("learning × rule, rank chosen on training", "rule_times_learned_rank", "")
    line("template prior (best single template)", "template_prior", "")
    random_line("random")
    ceiling_line("ceiling (objects with a successful candidate)")
    best_line("ours, the paper's protocol (best cell, τ read off the test folds)", 0)
    paper_line("paper (best cell)")
  } else if (table == "predictors") {
    header("predictor (Avg-1; what is chosen on training)")
    line("**everything chosen on training, the scorer included** (learned, rule or fused, per split; ρ or τ)", "chosen_scorer", "relation")
    line("**learned**: relation, σ, M, voting particles, per-object rank ρ", "chosen", "relation")
    line("learned, the same choices at an absolute τ", "chosen_tau", "")
    line("learned, a pooled rank ρ", "chosen_pooled", "")
    line("rule's gate, then the learned P (τ)", "rule_then_learned", "")
    line("rule's gate, then the learned P (ρ)", "rule_then_learned_rank", "")
    line("learning × rule, F = P · s (τ)", "rule_times_learned", "")
    line("learning × rule, F = P · s (ρ)", "rule_times_learned_rank", "")
    line("geometric rule (τ)", "rule_baseline", "")
    line("geometric rule (ρ)", "rule_baseline_rank", "")
    line("one database for every set (τ)", "agnostic", "relation")
    line("one database for every set (ρ)", "agnostic_rank", "relation")
    for (k = 1; k <= nagrel; ++k) {
      line("one database for every set, " agrels[k] " alone (τ)", "agnostic_relation_" agrels[k], "")
      line("one database for every set, " agrels[k] " alone (ρ)", "agnostic_relation_rank_" agrels[k], "")
    }
    line("template prior (the better template)", "template_prior", "relation")
    line("SidePinch alone", "template_SidePinch", "")
    line("Top alone", "template_Top", "")
    random_line("random")
    best_line("best cell, τ read off the test folds (the paper's protocol)", 1)
    paper_line("paper, best cell")
  } else if (table == "voting") {
    print "| set | relation | σ | top Avg-1 | τ at top | Avg-2 at top | coverage | DB particles |"
    print "|---|---|---|---|---|---|---|---|"
    for (k = 1; k <= nsets; ++k) for (j = 1; j <= nvote[sets[k]]; ++j) {
      r = vote[sets[k], j]
      printf "| %s | %s | %s | %s | %s | %s | %s | %.0f |\n", sets[k], field(r, "relation"), field(r, "sigma"),
             num(field(r, "top_avg1")), num(field(r, "tau_at_top")), num(field(r, "top_avg2")),
             num(field(r, "coverage_at_top")), field(r, "db_particles")
    }
  } else if (table == "direct") {
    print "| set | relation | σ | Avg-2 (ours) | Avg-1 (ours) | paper, Table 1 (σ 5) |"
    print "|---|---|---|---|---|---|"
    for (k = 1; k <= nsets; ++k) for (j = 1; j <= ndirect[sets[k]]; ++j) {
      r = direct[sets[k], j]; rel = field(r, "relation"); sg = field(r, "sigma")
      pt = (sg == 5 && ((sets[k], rel) in table1)) ? table1[sets[k], rel] : "–"
      printf "| %s | %s | %s | %s | %s | %s |\n", sets[k], rel, sg, num(field(r, "top_avg2")),
             num(field(r, "top_avg1")), pt
    }
  } else if (table == "source") {
    source_line()
  } else {
    print "results_tables.sh: unknown table " table > "/dev/stderr"; exit 2
  }
}
AWK
}

all_tables=(headline predictors voting direct source)

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
begin_re='^<!-- BEGIN results_tables\.sh ([a-z]+)( ([A-Za-z0-9_./-]+))? -->$'

# FILE with every generated block replaced by its table from RUN (or from
# the run its BEGIN line names), on stdout.
rewrite() {
  local run=$1 file=$2 line name="" state=out
  while IFS= read -r line || [[ -n $line ]]; do
    if [[ $state == out && $line =~ $begin_re ]]; then
      name=${BASH_REMATCH[1]}
      local from=$run
      [[ -z ${BASH_REMATCH[3]} ]] || from=$root/${BASH_REMATCH[3]}
      printf '%s\n\n' "$line"
      table "$from" "$name"
      echo
      state=in
    elif [[ $state == in && $line == '<!-- END results_tables.sh -->' ]]; then
      printf '%s\n' "$line"
      state=out
    elif [[ $state == out ]]; then
      printf '%s\n' "$line"
    fi
  done <"$file"
  [[ $state == out ]] || die "$file: block '$name' has no END marker"
}

case ${1:-} in
  --update | --check)
    mode=$1
    (($# >= 3)) || die "usage: $0 $mode RUN FILE..."
    run=$2
    shift 2
    status=0
    for f in "$@"; do
      [[ -f $f ]] || die "no $f"
      grep -q '^<!-- BEGIN results_tables\.sh ' "$f" || die "$f has no generated block"
      new=$(rewrite "$run" "$f")
      if [[ $mode == --update ]]; then
        printf '%s\n' "$new" >"$f.tmp" && mv "$f.tmp" "$f"
      elif ! diff -u "$f" <(printf '%s\n' "$new") >&2; then
        echo "results_tables.sh: $f differs from $run/summary.csv (run: $0 --update $run $f)" >&2
        status=1
      fi
    done
    exit $status
    ;;
  --import)
    (($# == 3)) || die "usage: $0 --import OUT RUN"
    out=$2 run=$3
    [[ -f $out/summary.csv && -f $out/REPORT.md ]] || die "$out is not a reproduce output folder"
    mkdir -p "$run"
    cp "$out/summary.csv" "$run/summary.csv"
    provenance "$out" >"$run/run.txt"
    ;;
  "" | -h | --help)
    sed -n '3,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'
    ;;
  *)
    run=$1
    shift
    (($#)) || set -- "${all_tables[@]}"
    for t in "$@"; do
      table "$run" "$t"
      echo
    done
    ;;
esac
