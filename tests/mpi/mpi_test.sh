#!/usr/bin/env bash
# The MPI build's tests (ctest registers them only with -DADAPTUNE_WITH_MPI=ON): on localhost,
# oversubscribed, as root when CI runs as root.
#   mpi_test.sh BIN MPIEXEC CONFIG CASE
# CASE: map     - mpirun -np 1, 2, 3 give the plain run's map files
#       tune    - the same for a small tuning
#       pareto  - the same for two small fronts (-np 3)
#       montecarlo - the same for 30 samples (-np 2, 3)
#       killed  - a killed rank ends the job with a non-zero exit and a message; the run
#                 resumed from its checkpoint (with another rank count) equals an uninterrupted
#                 one
#       refused - a subcommand that does not distribute is refused under mpirun with exit 2
set -uo pipefail
BIN=$1 MPIEXEC=$2 CONFIG=$3 CASE=$4
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_rmaps_base_oversubscribe=1
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
run() { "$MPIEXEC" --oversubscribe -np "$@"; }

# The data files of two result directories are the same bytes; result/map JSON the same but
# for their timing block (which says how the run was spread) and a checkpoint's checksum
# (which covers its timing).
same_results() {
  local a=$1 b=$2
  shift 2
  for f in "$@"; do
    case $f in
      *.json)
        python3 - "$a/$f" "$b/$f" <<'PY' || fail "$f differs between $a and $b"
import json, sys
x, y = (json.load(open(p)) for p in sys.argv[1:3])
for j in (x, y):
    j.pop("timing", None)
    j.pop("checksum", None)
sys.exit(0 if x == y else 1)
PY
        ;;
      *) cmp -s "$a/$f" "$b/$f" || fail "$f differs between $a and $b" ;;
    esac
  done
}

case $CASE in
  map)
    M=(map --config "$CONFIG" --controllers baseline,mrac,l1 --axis plant.Ma=-1:0.5:4
       --axis plant.Mq=-1.5:0:3 --no-plot --quiet)
    "$BIN" "${M[@]}" --out "$TMP/plain" >/dev/null || fail "plain map"
    for np in 1 2 3; do
      # The same --out path as the plain run: map.json's rerun line names it.
      mv "$TMP/plain" "$TMP/keep"
      run "$np" "$BIN" "${M[@]}" --out "$TMP/plain" >/dev/null || fail "map with -np $np"
      same_results "$TMP/keep" "$TMP/plain" map.csv map.json config.json
      python3 -c "import json,sys; t=json.load(open('$TMP/plain/map.json'))['timing']; \
sys.exit(0 if t.get('ranks', 1) == $np else 1)" || fail "map.json timing.ranks != $np"
      rm -rf "$TMP/plain"
      mv "$TMP/keep" "$TMP/plain"
    done
    echo "map: -np 1, 2, 3 give the plain run's files"
    ;;
  montecarlo)
    C=(montecarlo --config "$CONFIG" --controllers baseline,mrac,l1 --samples 30 --no-plot --quiet)
    "$BIN" "${C[@]}" --out "$TMP/plain" >/dev/null || fail "plain montecarlo"
    for np in 2 3; do
      mv "$TMP/plain" "$TMP/keep"
      run "$np" "$BIN" "${C[@]}" --threads 1 --out "$TMP/plain" >/dev/null ||
        fail "montecarlo with -np $np"
      same_results "$TMP/keep" "$TMP/plain" samples.csv summary.json config.json
      rm -rf "$TMP/plain"
      mv "$TMP/keep" "$TMP/plain"
    done
    echo "montecarlo: -np 2, 3 give the plain run's files"
    ;;
  tune)
    T=(tune --config "$CONFIG" --controller mrac --population 8 --max-generations 3 --quiet)
    "$BIN" "${T[@]}" --out "$TMP/plain" >/dev/null || fail "plain tune"
    for np in 2 3; do
      run "$np" "$BIN" "${T[@]}" --threads 1 --out "$TMP/np$np" >/dev/null ||
        fail "tune with -np $np"
      same_results "$TMP/plain" "$TMP/np$np" history.csv tuned.json result.json checkpoint.json
    done
    echo "tune: -np 2, 3 give the plain run's files"
    ;;
  pareto)
    P=(pareto --config "$CONFIG" --controllers mrac,l1 --population 8 --max-generations 1 --quiet)
    "$BIN" "${P[@]}" --out "$TMP/plain" >/dev/null || fail "plain pareto"
    mv "$TMP/plain" "$TMP/keep"
    run 3 "$BIN" "${P[@]}" --threads 1 --out "$TMP/plain" >/dev/null || fail "pareto with -np 3"
    same_results "$TMP/keep" "$TMP/plain" front.csv history.csv
    python3 - "$TMP/keep/front.json" "$TMP/plain/front.json" <<'PY' || fail "front.json differs"
import json, sys
x, y = (json.load(open(p)) for p in sys.argv[1:3])
for j in (x, y):
    j.pop("timing", None)
    for f in j["fronts"]:
        f.pop("search_wall_s")  # wall times
        f.pop("verification_wall_s")
sys.exit(0 if x == y else 1)
PY
    echo "pareto: -np 3 gives the plain run's fronts"
    ;;
  killed)
    T=(tune --config "$CONFIG" --controller l1 --population 8 --max-generations 6 --quiet)
    "$BIN" "${T[@]}" --out "$TMP/whole" >/dev/null || fail "uninterrupted tune"
    run 3 "$BIN" "${T[@]}" --threads 1 --out "$TMP/cut" >"$TMP/log" 2>&1 &
    job=$!
    # Wait for the first checkpoint, then kill rank 2 (its environment names its rank).
    for _ in $(seq 1 600); do
      [ -f "$TMP/cut/checkpoint.json" ] && break
      sleep 0.1
    done
    [ -f "$TMP/cut/checkpoint.json" ] || fail "no checkpoint before the kill"
    victim=""
    for p in $(pgrep -f -- "--out $TMP/cut"); do
      if tr '\0' '\n' <"/proc/$p/environ" 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=2"; then
        victim=$p
      fi
    done
    [ -n "$victim" ] || fail "rank 2 not found"
    kill -9 "$victim"
    wait "$job"
    rc=$?
    [ "$rc" -ne 0 ] || fail "mpirun exited 0 after a rank was killed"
    grep -qiE "signal 9|killed|exited on signal" "$TMP/log" || fail "no message: $(cat "$TMP/log")"
    [ ! -f "$TMP/cut/result.json" ] || fail "a result.json after the kill"
    echo "killed rank: exit $rc, $(grep -iE 'signal 9|killed' "$TMP/log" | head -1)"
    # Resumed with 2 ranks, it finishes as the uninterrupted run did.
    run 2 "$BIN" tune --resume "$TMP/cut" --threads 1 --quiet >/dev/null || fail "resume"
    same_results "$TMP/whole" "$TMP/cut" history.csv tuned.json
    python3 - "$TMP/whole/result.json" "$TMP/cut/result.json" <<'PY' || fail "result.json differs"
import json, sys
x, y = (json.load(open(p)) for p in sys.argv[1:3])
for j in (x, y):
    j.pop("timing", None)
sys.exit(0 if x == y else 1)
PY
    echo "killed rank: the resumed run equals the uninterrupted one"
    ;;
  refused)
    out=$(run 2 "$BIN" simulate --config "$CONFIG" --out "$TMP/s" 2>&1)
    rc=$?
    [ "$rc" -eq 2 ] || fail "simulate under mpirun -np 2 exited $rc: $out"
    echo "$out" | grep -q "only tune, pareto, map and montecarlo distribute" || fail "no message: $out"
    [ ! -e "$TMP/s" ] || fail "simulate wrote under mpirun"
    echo "refused: $out"
    ;;
  *) fail "unknown case $CASE" ;;
esac
