#!/usr/bin/env bash
# The speed figures of the project, from a Release build (scripts/build.sh), on this machine:
#   1. the simulation kernel: one 25 s tuning-scenario run per controller (target <= 5 ms),
#   2. the tuner's margin check and the full margin search, 1 and 2 threads,
#   3. the tuning benchmark: GA tuning of MRAC and of L1 on the paper case (population 50, until
#      stall or 60 generations, seed 1), 1 thread then 2 threads (targets: both 2-thread tunings
#      together <= 300 s, speedup >= 1.8, identical results).
# Every figure is one JSON line on stdout. Each kernel figure is also taken pinned to each CPU
# (taskset), because the two vCPUs of a shared host need not run equally fast, and the tuning
# speedup can only be read against that.
#   bash scripts/bench.sh            # everything (about 8 minutes on 2 cores)
#   bash scripts/bench.sh --quick    # tunings stopped after 12 generations (about 2 minutes)
set -euo pipefail
cd "$(dirname "$0")/.."
generations=60
[[ "${1:-}" == "--quick" ]] && generations=12
bash scripts/build.sh >&2
bin=build/bin/adaptune
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

for c in baseline mrac l1; do
  "$bin" bench --controller "$c" --runs 300
  for cpu in $(seq 0 $(($(nproc) - 1))); do
    echo "{\"cpu\":$cpu,$(taskset -c "$cpu" "$bin" bench --controller "$c" --runs 300 | cut -c2-)"
  done
done
for th in 1 2; do
  "$bin" bench --controller mrac --what tdm_check --runs 20 --threads "$th"
  "$bin" bench --controller l1 --what tdm --runs 10 --threads "$th"
done

# A value from result.json (nlohmann::json's dump, one key per line; the first match is the
# best individual's, which comes first).
field() { grep -m1 "\"$2\":" "$1" | sed -E 's/.*: *"?([^",]*)"?,?$/\1/'; }
timing='"(elapsed_total_s|evaluations_per_s|search_s|threads|wall_s)"'
declare -A wall
for c in mrac l1; do
  for th in 1 2; do
    dir="$out/$c-$th"
    "$bin" tune --controller "$c" --seed 1 --threads "$th" --max-generations "$generations" \
      --quiet --out "$dir"
    wall[$c-$th]=$(field "$dir/result.json" wall_s)
    echo "{\"what\":\"tune\",\"controller\":\"$c\",\"threads\":$th,\"wall_s\":${wall[$c-$th]},\
\"evaluations\":$(field "$dir/result.json" evaluations),\
\"generations\":$(field "$dir/result.json" generations),\"J\":$(field "$dir/result.json" J),\
\"time_delay_margin_s\":$(field "$dir/result.json" time_delay_margin_s),\
\"feasible\":$(field "$dir/result.json" feasible)}"
  done
  # Same seed, 1 vs 2 threads: every number but the timings must agree bit for bit.
  if ! diff <(grep -Ev "$timing" "$out/$c-1/result.json") \
    <(grep -Ev "$timing" "$out/$c-2/result.json") >&2; then
    echo "bench: $c: result.json differs between 1 and 2 threads" >&2
    exit 1
  fi
done
awk -v m1="${wall[mrac-1]}" -v l1="${wall[l1-1]}" -v m2="${wall[mrac-2]}" -v l2="${wall[l1-2]}" \
  -v g="$generations" 'BEGIN {
    printf "{\"what\":\"tune_speedup\",\"max_generations\":%d,\"wall_1_thread_s\":%.2f,", g, m1 + l1
    printf "\"wall_2_threads_s\":%.2f,\"speedup_mrac\":%.3f,\"speedup_l1\":%.3f,", m2 + l2, m1 / m2, l1 / l2
    printf "\"speedup\":%.3f}\n", (m1 + l1) / (m2 + l2) }'
