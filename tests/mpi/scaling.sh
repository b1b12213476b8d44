#!/usr/bin/env bash
# Side-by-side timing of `afford simulate` (docs/distributed.md): one process
# with 1 and 2 threads against 2 and 4 MPI ranks of 1 thread, interleaved
# over REPEATS rounds, every output compared byte for byte with the first.
# Not a CTest test (it takes minutes).
#   bash tests/mpi/scaling.sh [AFFORD] [REPEATS] [simulate flags...]
# default: build/bin/afford, 2 rounds, --set box
# BASELINE=OTHER_AFFORD in the environment also times OTHER_AFFORD under 2
# ranks in every round (e.g. the binary of an earlier commit, side by side).
set -u
afford=${1:-build/bin/afford}
repeats=${2:-2}
shift 2 2>/dev/null || shift $#
flags=("$@")
[ ${#flags[@]} -gt 0 ] || flags=(--set box)
launch=(mpirun)
if mpirun --version 2>&1 | grep -qi "open-\?mpi\|openrte"; then
  launch+=(--oversubscribe --bind-to none)
  [ "$(id -u)" -eq 0 ] && launch+=(--allow-run-as-root)
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "machine: $(nproc) cores, $(uname -srm); flags: ${flags[*]} --no-cache"
printf '%-18s %8s %8s %8s %10s  %s\n' config wall_s cpu_s seconds grasps/s "load average (1, 5, 15 min) before"
run() {  # name, command...
  local name=$1 out
  shift
  out=$work/$name.csv
  local load
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  local t0 t1 line
  t0=$(date +%s.%N)
  # cpu_s: user + system time of the process and its children (every rank).
  line=$(/usr/bin/time -f "%U %S" -o "$work/cpu" "$@" "${flags[@]}" --no-cache --quiet \
    --out "$out" | tail -1)
  t1=$(date +%s.%N)
  local cpu
  cpu=$(tail -1 "$work/cpu" | awk '{printf "%.2f", $1 + $2}')
  local s g
  s=$(sed -n 's/.* seconds=\([0-9.]*\).*/\1/p' <<<"$line")
  g=$(sed -n 's/.*grasps_per_second=\([0-9.]*\).*/\1/p' <<<"$line")
  printf '%-18s %8.2f %8s %8s %10s  %s\n' "$name" "$(echo "$t1 - $t0" | bc)" "$cpu" "$s" "$g" \
    "$load"
  if [ -e "$work/reference.csv" ]; then
    cmp -s "$work/reference.csv" "$out" || echo "  DIFFERS from 1 process x 1 thread: $name"
  else
    cp "$out" "$work/reference.csv"
    echo "  ($(sed -n 's/^grasps=\([0-9]*\).*/\1/p' <<<"$line") grasps)"
  fi
}
for round in $(seq "$repeats"); do
  echo "round $round"
  run "1proc_x_1thread" "$afford" simulate --threads 1
  run "1proc_x_2threads" "$afford" simulate --threads 2
  run "2ranks_x_1thread" "${launch[@]}" -n 2 "$afford" simulate --threads 1
  run "4ranks_x_1thread" "${launch[@]}" -n 4 "$afford" simulate --threads 1
  if [ -n "${BASELINE:-}" ]; then
    run "2ranks_baseline" "${launch[@]}" -n 2 "$BASELINE" simulate --threads 1
  fi
done
