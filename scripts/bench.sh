#!/usr/bin/env bash
# The speed figures of the project, from a Release build (scripts/build.sh), on this machine:
#   1. the simulation kernel: one 25 s tuning-scenario run per controller (target <= 2 ms;
#      for MRAC and L1 the spread of 5 repetitions on each CPU, single_run_spread, with the
#      core's clock and adder throughput before and after, host: scripts/host_probe.c),
#      the batched lockstep kernel's throughput per run against it (B = 2, 4, 8 lanes), and on
#      a CPU with AVX-512 the single-run kernel of x86-64 against the AVX-512 one (kernel_isa),
#   2. the tuner's margin check and the full margin search, 1 and 2 threads; the Ma x Mq map
#      with 1 and 2 threads (the same map.csv; the fastest of 5 of each) and its speedup,
#   3. the tuning benchmark: GA tuning of MRAC and of L1 on the paper case (population 50, until
#      stall or 60 generations, seed 1), 1 thread then 2 threads (targets: both 2-thread tunings
#      together <= 300 s, speedup >= 1.8, identical results); around the maps and each tuning,
#      the host probe on two CPUs at once (host_pair), and the tunings' speedup also in cycles of
#      the probes' clock (cycle_speedup_*), which corrects for a drift of the host's clock
#      between the probes, not for a slowdown at the same clock.
# Every figure is one JSON line on stdout. Each kernel figure is also taken pinned to each CPU
# (taskset), because the two vCPUs of a shared host need not run equally fast, and the tuning
# speedup can only be read against that.
# The host's share of each vCPU drifts by 10-20 % over minutes here, and a 2-thread run needs
# both at once, so every tuning runs twice by default (--reps N: N times), interleaved, and the
# speedup is taken from the fastest wall time of each.
#   4. this build's single-run and batched kernels against another commit's, built beside it in
#      build-rev/<commit> (interleaved, pinned, the fastest of 7 of each): by default the newest
#      release tag (v*) if there is one and it is not HEAD, or --against REV; --against none skips,
#   5. with --full-profile, the wall time of `reproduce --profile full` (2 threads) and its stages
#      (pipeline.json): tunings, fronts, Monte Carlo and worst cases, the rest.
#   bash scripts/bench.sh                # 1-3, and 4 if there is a release tag (about 10 minutes
#                                        # on 2 cores, and the other build's, cached in build-rev/)
#   bash scripts/bench.sh --quick        # tunings stopped after 12 generations (about 3 minutes)
#   bash scripts/bench.sh --reps 3       # each tuning three times (2 by default)
#   bash scripts/bench.sh --against c9873f8 --full-profile   # and the full profile (25 minutes)
set -euo pipefail
cd "$(dirname "$0")/.."
generations=60
reps=2
against=""
full_profile=0
while [[ $# -gt 0 ]]; do
  case "$1" in
    --quick) generations=12 ;;
    --full-profile) full_profile=1 ;;
    --against)
      against="${2:-}"
      [[ -n "$against" ]] || {
        echo "bench.sh: --against needs a commit, a tag or none" >&2
        exit 2
      }
      shift
      ;;
    --reps)
      reps="${2:-}"
      [[ "$reps" =~ ^[1-9][0-9]*$ ]] || {
        echo "bench.sh: --reps needs a positive integer" >&2
        exit 2
      }
      shift
      ;;
    *)
      echo "bench.sh: unknown option $1 (--quick, --reps N, --against REV|none, --full-profile)" >&2
      exit 2
      ;;
  esac
  shift
done
bash scripts/build.sh >&2
bin=build/bin/adaptune
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# The CPUs this process may run on, as taskset lists them ("0,1" or "0-3"), one per element.
cpus=($(taskset -cp $$ | sed 's/.*: //' | tr ',' '\n' |
  awk -F- '{ for (i = $1; i <= ($2 == "" ? $1 : $2); ++i) print i }'))
# keep_min ARRAY KEY VALUE: ARRAY[KEY] becomes VALUE if it is unset or VALUE is smaller.
keep_min() {
  local -n into=$1
  if [[ -z "${into[$2]:-}" ]] || awk -v a="$3" -v b="${into[$2]}" 'BEGIN{exit !(a < b)}'; then
    into[$2]=$3
  fi
}

for c in baseline mrac l1; do
  "$bin" bench --controller "$c" --runs 300
  for cpu in "${cpus[@]}"; do
    line=$(taskset -c "$cpu" "$bin" bench --controller "$c" --runs 300)
    echo "{\"cpu\":$cpu,${line#\{}"
  done
done
# Value of a numeric key in a one-line JSON object (nlohmann::json's dump).
num() { sed -E "s/.*\"$2\":([^,}]*).*/\1/" <<<"$1"; }
# The host's state for reading the kernels' figures (scripts/host_probe.c): the core clock and
# the scalar adder throughput, pinned to a CPU, before and after that CPU's timings.
cc -O2 -o "$out/host_probe" scripts/host_probe.c
probe_host() { echo "{\"cpu\":$1,\"at\":\"$2\",$(taskset -c "$1" "$out/host_probe" | sed 's/^{//')"; }
# The same probe on two CPUs at once (the first two this script may run on), for the 2-thread
# figures: an adder throughput near 1 a cycle on both means the host ran the two vCPUs as the
# two threads of one physical core (seen once on the AVX-512 host), which halves what a second
# thread can add.
# Sets pair_clock, the mean of the two clocks (GHz; empty with fewer than two CPUs).
pair_clock=""
pair_cpus=("${cpus[@]:0:2}")
probe_pair() {
  [[ ${#pair_cpus[@]} == 2 ]] || return 0
  taskset -c "${pair_cpus[0]}" "$out/host_probe" >"$out/probe-a" &
  local first=$!
  taskset -c "${pair_cpus[1]}" "$out/host_probe" >"$out/probe-b"
  wait "$first"
  local a b
  a=$(cat "$out/probe-a")
  b=$(cat "$out/probe-b")
  printf '{"what":"host_pair","at":"%s","cpus":[%s,%s],"clock_ghz":[%s,%s],' "$1" \
    "${pair_cpus[0]}" "${pair_cpus[1]}" "$(num "$a" clock_ghz)" "$(num "$b" clock_ghz)"
  printf '"scalar_fp_adds_per_cycle":[%s,%s]}\n' "$(num "$a" scalar_fp_adds_per_cycle)" \
    "$(num "$b" scalar_fp_adds_per_cycle)"
  pair_clock=$(awk -v x="$(num "$a" clock_ghz)" -v y="$(num "$b" clock_ghz)" \
    'BEGIN { printf "%.4f", (x + y) / 2 }')
}
# The one-run figure as the issue of record states it: five repetitions of `bench --runs 200`
# (the default kernel) per controller, on each CPU, their spread against 2 ms.
for cpu in "${cpus[@]}"; do
  probe_host "$cpu" before
  for c in mrac l1; do
    times=()
    for rep in 1 2 3 4 5; do
      line=$(taskset -c "$cpu" "$bin" bench --controller "$c" --runs 200)
      times+=("$(num "$line" seconds_per_run)")
    done
    kernel=$(sed -E 's/.*"kernel":"([^"]*)".*/\1/' <<<"$line")
    printf '%s\n' "${times[@]}" | awk -v c="$c" -v cpu="$cpu" -v k="$kernel" '
      NR == 1 || $1 < lo { lo = $1 } NR == 1 || $1 > hi { hi = $1 }
      END {
        printf "{\"what\":\"single_run_spread\",\"controller\":\"%s\",\"cpu\":%d,", c, cpu
        printf "\"kernel\":\"%s\",\"reps\":5,\"runs\":200,\"min_s\":%.4g,\"max_s\":%.4g,", k, lo, hi
        printf "\"target_s\":0.002,\"met\":%s}\n", hi <= 0.002 ? "true" : "false" }'
  done
  probe_host "$cpu" after
done
# The batched lockstep kernel (B lanes per call) against the single-run kernel (B = 1), pinned
# to the last CPU of this process, measured here, one after the other: throughput per run. Three
# interleaved repetitions (B = 1, 2, 4, 8, then again), the fastest of each, so that the host's
# drift over a minute does not land on one figure.
cpu=${cpus[-1]}
# time_into KEY ARGS...: one `bench ARGS` pinned to $cpu, its line printed and its
# seconds_per_run kept in fastest[KEY] if it is the fastest so far.
time_into() {
  local key="$1" line v
  shift
  line=$(taskset -c "$cpu" "$bin" bench "$@")
  echo "$line"
  v=$(num "$line" seconds_per_run)
  keep_min fastest "$key" "$v"
}
for c in baseline mrac l1; do
  declare -A fastest=()
  for rep in 1 2 3; do
    for b in 1 2 4 8; do
      time_into "$b" --controller "$c" --runs 400 --batch "$b"
    done
  done
  for b in 2 4 8; do
    awk -v c="$c" -v b="$b" -v s1="${fastest[1]}" -v sb="${fastest[$b]}" 'BEGIN {
      printf "{\"what\":\"batch_throughput\",\"controller\":\"%s\",\"batch\":%d,\"reps\":3,", c, b
      printf "\"single_run_s\":%.4g,\"per_lane_run_s\":%.4g,\"ratio\":%.3f}\n", s1, sb, s1 / sb }'
  done
done
# The single-run kernel's instruction sets (bench --kernel), where the CPU has AVX-512: x86-64's
# kernel against the AVX-512 one, pinned as above, interleaved, the fastest of 3 of each.
# (bench --kernel avx512 exits 2 on a CPU without it; anything else but 0 is a failure.)
probe=0
"$bin" bench --controller mrac --runs 1 --kernel avx512 >/dev/null 2>&1 || probe=$?
[[ $probe == 0 || $probe == 2 ]] || {
  echo "bench.sh: bench --kernel avx512 failed (exit $probe)" >&2
  exit 1
}
if [[ $probe == 0 ]]; then
  for c in baseline mrac l1; do
    declare -A fastest=()
    for rep in 1 2 3; do
      for k in generic avx512; do
        time_into "$k" --controller "$c" --runs 300 --kernel "$k"
      done
    done
    awk -v c="$c" -v g="${fastest[generic]}" -v w="${fastest[avx512]}" 'BEGIN {
      printf "{\"what\":\"kernel_isa\",\"controller\":\"%s\",\"reps\":3,", c
      printf "\"generic_s\":%.4g,\"avx512_s\":%.4g,\"ratio\":%.3f}\n", g, w, g / w }'
  done
fi
for th in 1 2; do
  "$bin" bench --controller mrac --what tdm_check --runs 20 --threads "$th"
  "$bin" bench --controller l1 --what tdm --runs 10 --threads "$th"
done
# The paper case's Ma x Mq map with 1 and 2 threads, interleaved, the fastest of 5 of each (the
# host's drift, as for the kernels), and the speedup; every map.csv the same as the first.
declare -A mapwall pairwall
probe_pair "before the maps"
for rep in 1 2 3 4 5; do
  for th in 1 2; do
    "$bin" map --threads "$th" --no-plot --quiet --out "$out/map-$th-$rep" >&2
    w=$(grep -m1 '"wall_time_s":' "$out/map-$th-$rep/map.json" | sed -E 's/^[^:]*: *//; s/,$//')
    keep_min mapwall "$th" "$w"
    pairwall[$th-$rep]=$w
    cmp -s "$out/map-1-1/map.csv" "$out/map-$th-$rep/map.csv" || {
      echo "bench: map.csv of $th threads (repetition $rep) differs from the first" >&2
      exit 1
    }
  done
done
probe_pair "after the maps"
# speedup: of the fastest of each; pair_speedups: of each repetition's pair, run back to back
# (a ratio above 2 means the host changed speed between them).
pairs=""
for rep in 1 2 3 4 5; do pairs="$pairs ${pairwall[1-$rep]} ${pairwall[2-$rep]}"; done
awk -v w1="${mapwall[1]}" -v w2="${mapwall[2]}" -v p="$pairs" 'BEGIN {
  printf "{\"what\":\"map_speedup\",\"reps\":5,\"wall_1_thread_s\":%.3f,\"wall_2_threads_s\":%.3f,", w1, w2
  n = split(p, w, " ")
  printf "\"speedup\":%.3f,\"pair_speedups\":[", w1 / w2
  for (i = 1; i < n; i += 2) printf "%s%.3f", (i > 1 ? "," : ""), w[i] / w[i + 1]
  printf "]}\n" }'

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
declare -A wall cycles
# The probe after one tuning is the one before the next.
probe_pair "before the tunings"
for rep in $(seq 1 "$reps"); do
  for c in mrac l1; do
    for th in 1 2; do
      dir="$out/$c-$th-$rep"
      clock_before=$pair_clock
      "$bin" tune --controller "$c" --seed 1 --threads "$th" --max-generations "$generations" \
        --quiet --out "$dir" >&2
      w=$(field "$dir/result.json" wall_time_s)
      probe_pair "after $c, $th thread(s), repetition $rep"
      keep_min wall "$c-$th" "$w"
      # The run's wall time in cycles of the probes' mean clock before and after it (Gcycles;
      # the mean of both CPUs, as a 1-thread run may run on either): the host's clock drifts by
      # up to 20 % within minutes here, which the wall time carries.
      gcycles=""
      if [[ -n "$pair_clock" ]]; then
        gcycles=$(awk -v w="$w" -v a="$clock_before" -v b="$pair_clock" \
          'BEGIN { printf "%.3f", w * (a + b) / 2 }')
        keep_min cycles "$c-$th" "$gcycles"
      fi
      evaluations=$(field "$dir/result.json" evaluations)
      gens=$(field "$dir/result.json" generations)
      J=$(field "$dir/result.json" J)
      margin=$(field "$dir/result.json" time_delay_margin_s)
      feasible=$(field "$dir/result.json" feasible)
      echo "{\"what\":\"tune\",\"controller\":\"$c\",\"threads\":$th,\"rep\":$rep,\"wall_s\":$w,\
\"evaluations\":$evaluations,\"generations\":$gens,\"J\":$J,\"time_delay_margin_s\":$margin,\
\"feasible\":$feasible,\"gcycles\":${gcycles:-null}}"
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
  -v cm1="${cycles[mrac-1]:-}" -v cl1="${cycles[l1-1]:-}" -v cm2="${cycles[mrac-2]:-}" \
  -v cl2="${cycles[l1-2]:-}" -v g="$generations" -v n="$reps" 'BEGIN {
    printf "{\"what\":\"tune_speedup\",\"max_generations\":%d,\"reps\":%d,", g, n
    printf "\"wall_1_thread_s\":%.2f,\"wall_2_threads_s\":%.2f,", m1 + l1, m2 + l2
    printf "\"speedup_mrac\":%.3f,\"speedup_l1\":%.3f,", m1 / m2, l1 / l2
    printf "\"speedup\":%.3f", (m1 + l1) / (m2 + l2)
    # The same of the fewest cycles of each (wall time at the probes mean clock): a drift of
    # the host clock between the runs is taken out, a slowdown at the same clock is not.
    if (cm1 != "") printf ",\"cycle_speedup_mrac\":%.3f,\"cycle_speedup_l1\":%.3f", cm1 / cm2, cl1 / cl2
    printf "}\n" }'

# 4. This build's kernels against another commit's (the newest release tag by default).
if [[ -z "$against" ]]; then
  against=$(git describe --tags --abbrev=0 --match 'v*' 2>/dev/null || true)
  if [[ -n "$against" && "$(git rev-parse "$against^{commit}")" == "$(git rev-parse HEAD)" ]]; then
    against=""
  fi
  [[ -n "$against" ]] || echo '{"what":"against","skipped":"no release tag before HEAD (--against REV chooses a commit)"}'
fi
if [[ -n "$against" && "$against" != none ]]; then
  rev=$(git rev-parse --short=12 "$against^{commit}") || {
    echo "bench.sh: --against $against: no such commit" >&2
    exit 2
  }
  tree="build-rev/$rev"
  if [[ ! -x "$tree/build/bin/adaptune" ]]; then
    rm -rf "$tree"
    mkdir -p build-rev
    git archive --format=tar --prefix="$rev/" "$rev" | tar -x -C build-rev
    (cd "$tree" && CCACHE_BASEDIR="$PWD" cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null &&
      CCACHE_BASEDIR="$PWD" cmake --build build -j"$(nproc)" --target adaptune) >&2
  fi
  # seconds_per_run of one kernel figure of this build (new) or of the other one (old, which runs
  # from its own tree with its own config files); empty if the other build has no such figure
  # (an older bench without --batch fails, and its line says so).
  kernel() {
    if [[ $1 == old ]]; then
      (cd "$tree" && taskset -c "$cpu" build/bin/adaptune bench --controller "$2" --runs 200 \
        --batch "$3" 2>/dev/null) || true
    else
      taskset -c "$cpu" "$bin" bench --controller "$2" --runs 200 --batch "$3"
    fi | sed -nE 's/.*"seconds_per_run":([^,}]*).*/\1/p'
  }
  is_less() { awk -v a="$1" -v b="$2" 'BEGIN { exit !(b == "" || a < b) }'; }
  for c in baseline mrac l1; do
    for b in 1 4; do
      best_new="" best_old=""
      for rep in 1 2 3 4 5 6 7; do
        v=$(kernel new "$c" "$b")
        if is_less "$v" "$best_new"; then best_new=$v; fi
        v=$(kernel old "$c" "$b")
        if [[ -n "$v" ]] && is_less "$v" "$best_old"; then best_old=$v; fi
      done
      if [[ -z "$best_old" ]]; then
        echo "{\"what\":\"against\",\"rev\":\"$rev\",\"controller\":\"$c\",\"batch\":$b,\"skipped\":\"no such figure in $rev, or its bench failed\"}"
        continue
      fi
      awk -v c="$c" -v b="$b" -v r="$rev" -v n="$best_new" -v o="$best_old" 'BEGIN {
        printf "{\"what\":\"against\",\"rev\":\"%s\",\"controller\":\"%s\",\"batch\":%d,", r, c, b
        printf "\"this_s\":%.4g,\"rev_s\":%.4g,\"speedup\":%.3f}\n", n, o, o / n }'
    done
  done
fi

# 5. The full-profile reproduction, its wall time and its stages.
if [[ $full_profile == 1 ]]; then
  "$bin" reproduce --profile full --threads 2 --no-plot --quiet --out "$out/full" >&2
  python3 - "$out/full/pipeline.json" <<'PY'
import json, sys
p = json.load(open(sys.argv[1]))
groups = {"tunings": 0.0, "fronts": 0.0, "montecarlo_worstcase": 0.0, "rest": 0.0}
for s in p["stages"]:
    name, t = s["name"], s["wall_time_s"]
    key = ("tunings" if name.startswith("tune_") else "fronts" if name.startswith("pareto")
           else "montecarlo_worstcase" if name.startswith(("montecarlo", "worstcase")) else "rest")
    groups[key] += t
print(json.dumps({"what": "full_profile", "wall_s": round(p["timing"]["wall_time_s"], 1),
                  "stages_s": {k: round(v, 1) for k, v in groups.items()}}))
PY
fi
