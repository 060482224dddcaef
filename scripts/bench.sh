#!/usr/bin/env bash
# The speed figures of the project, from a Release build (scripts/build.sh), on this machine:
#   1. the simulation kernel: one 25 s tuning-scenario run per controller (target <= 2 ms),
#      and the batched lockstep kernel's throughput per run against it (B = 2, 4, 8 lanes),
#   2. the tuner's margin check and the full margin search, 1 and 2 threads; the Ma x Mq map
#      with 1 and 2 threads (the same map.csv) and its speedup,
#   3. the tuning benchmark: GA tuning of MRAC and of L1 on the paper case (population 50, until
#      stall or 60 generations, seed 1), 1 thread then 2 threads (targets: both 2-thread tunings
#      together <= 300 s, speedup >= 1.8, identical results).
# Every figure is one JSON line on stdout. Each kernel figure is also taken pinned to each CPU
# (taskset), because the two vCPUs of a shared host need not run equally fast, and the tuning
# speedup can only be read against that.
# The host's share of each vCPU drifts by 10-20 % over minutes here, so --reps N runs every
# tuning N times (interleaved) and the speedup is taken from the fastest wall time of each.
#   bash scripts/bench.sh                # everything (about 9 minutes on 2 cores)
#   bash scripts/bench.sh --quick        # tunings stopped after 12 generations (about 2 minutes)
#   bash scripts/bench.sh --reps 3       # each tuning three times
set -euo pipefail
cd "$(dirname "$0")/.."
generations=60
reps=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) generations=12 ;;
    --reps)
      reps="${2:-}"
      [[ "$reps" =~ ^[1-9][0-9]*$ ]] || {
        echo "bench.sh: --reps needs a positive integer" >&2
        exit 2
      }
      shift
      ;;
    *)
      echo "bench.sh: unknown option $1 (--quick, --reps N)" >&2
      exit 2
      ;;
  esac
  shift
done
bash scripts/build.sh >&2
bin=build/bin/adaptune
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT

for c in baseline mrac l1; do
  "$bin" bench --controller "$c" --runs 300
  # The CPUs this process may run on, as taskset lists them ("0,1" or "0-3").
  for cpu in $(taskset -cp $$ | sed 's/.*: //' | tr ',' '\n' |
    awk -F- '{ for (i = $1; i <= ($2 == "" ? $1 : $2); ++i) print i }'); do
    line=$(taskset -c "$cpu" "$bin" bench --controller "$c" --runs 300)
    echo "{\"cpu\":$cpu,${line#\{}"
  done
done
# Value of a numeric key in a one-line JSON object (nlohmann::json's dump).
num() { sed -E "s/.*\"$2\":([^,}]*).*/\1/" <<<"$1"; }
# The batched lockstep kernel (B lanes per call) against the single-run kernel (B = 1), pinned
# to the last CPU of this process, measured here, one after the other: throughput per run.
cpu=$(taskset -cp $$ | sed 's/.*: //' | tr ',' '\n' | awk -F- '{ print ($2 == "" ? $1 : $2) }' |
  tail -1)
for c in baseline mrac l1; do
  single=$(taskset -c "$cpu" "$bin" bench --controller "$c" --runs 400 --batch 1)
  echo "$single"
  for b in 2 4 8; do
    line=$(taskset -c "$cpu" "$bin" bench --controller "$c" --runs 400 --batch "$b")
    echo "$line"
    awk -v c="$c" -v b="$b" -v s1="$(num "$single" seconds_per_run)" \
      -v sb="$(num "$line" seconds_per_run)" 'BEGIN {
      printf "{\"what\":\"batch_throughput\",\"controller\":\"%s\",\"batch\":%d,", c, b
      printf "\"single_run_s\":%.4g,\"per_lane_run_s\":%.4g,\"ratio\":%.3f}\n", s1, sb, s1 / sb }'
  done
done
for th in 1 2; do
  "$bin" bench --controller mrac --what tdm_check --runs 20 --threads "$th"
  "$bin" bench --controller l1 --what tdm --runs 10 --threads "$th"
done
# The paper case's Ma x Mq map, 1 then 2 threads: the same map.csv, and the speedup.
declare -A mapwall
for th in 1 2; do
  "$bin" map --threads "$th" --no-plot --quiet --out "$out/map-$th" >&2
  mapwall[$th]=$(grep -m1 '"wall_time_s":' "$out/map-$th/map.json" | sed -E 's/^[^:]*: *//; s/,$//')
done
cmp -s "$out/map-1/map.csv" "$out/map-2/map.csv" || {
  echo "bench: map.csv differs between 1 and 2 threads" >&2
  exit 1
}
awk -v w1="${mapwall[1]}" -v w2="${mapwall[2]}" 'BEGIN {
  printf "{\"what\":\"map_speedup\",\"wall_1_thread_s\":%.3f,\"wall_2_threads_s\":%.3f,", w1, w2
  printf "\"speedup\":%.3f}\n", w1 / w2 }'

# The JSON value of a key of result.json (nlohmann::json's dump, one key per line, keys sorted:
# the first match is the best individual's). Fails loudly if the key is missing.
field() {
  local v
  v=$(grep -m1 "\"$2\":" "$1" | sed -E 's/^[^:]*: *//; s/,$//') || true
  [[ -n "$v" ]] || {
    echo "bench.sh: no \"$2\" in $1" >&2
    exit 1
  }
  echo "$v"
}
timing='"(elapsed_total_s|evaluations_per_s|search_s|threads|wall_time_s)"'
declare -A wall
for rep in $(seq 1 "$reps"); do
  for c in mrac l1; do
    for th in 1 2; do
      dir="$out/$c-$th-$rep"
      "$bin" tune --controller "$c" --seed 1 --threads "$th" --max-generations "$generations" \
        --quiet --out "$dir" >&2
      w=$(field "$dir/result.json" wall_time_s)
      if [[ -z "${wall[$c-$th]:-}" ]] || awk -v a="$w" -v b="${wall[$c-$th]}" 'BEGIN{exit !(a < b)}'; then
        wall[$c-$th]=$w
      fi
      evaluations=$(field "$dir/result.json" evaluations)
      gens=$(field "$dir/result.json" generations)
      J=$(field "$dir/result.json" J)
      margin=$(field "$dir/result.json" time_delay_margin_s)
      feasible=$(field "$dir/result.json" feasible)
      echo "{\"what\":\"tune\",\"controller\":\"$c\",\"threads\":$th,\"rep\":$rep,\"wall_s\":$w,\
\"evaluations\":$evaluations,\"generations\":$gens,\"J\":$J,\"time_delay_margin_s\":$margin,\
\"feasible\":$feasible}"
    done
    # Same seed, 1 vs 2 threads: every number but the timings must agree bit for bit.
    if ! diff <(grep -Ev "$timing" "$out/$c-1-$rep/result.json") \
      <(grep -Ev "$timing" "$out/$c-2-$rep/result.json") >&2; then
      echo "bench: $c: result.json differs between 1 and 2 threads" >&2
      exit 1
    fi
  done
done
awk -v m1="${wall[mrac-1]}" -v l1="${wall[l1-1]}" -v m2="${wall[mrac-2]}" -v l2="${wall[l1-2]}" \
  -v g="$generations" -v n="$reps" 'BEGIN {
    printf "{\"what\":\"tune_speedup\",\"max_generations\":%d,\"reps\":%d,", g, n
    printf "\"wall_1_thread_s\":%.2f,\"wall_2_threads_s\":%.2f,", m1 + l1, m2 + l2
    printf "\"speedup_mrac\":%.3f,\"speedup_l1\":%.3f,", m1 / m2, l1 / l2
    printf "\"speedup\":%.3f}\n", (m1 + l1) / (m2 + l2) }'
