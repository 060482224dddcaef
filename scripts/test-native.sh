#!/usr/bin/env bash
# The native job (.ci/run runs it after the normal suite): adaptune built with
# -DADAPTUNE_NATIVE=ON (-march=native, the building machine's instruction sets) in build-native/,
# and how far its results are from the default build's (build/, which scripts/test.sh builds
# first). The native build does not keep the default build's bits, so this is a tolerance, not
# an identity. For every controller bench runs:
#   - the tuning command's run (`simulate`, every sample as written, 10 significant digits): the
#     largest difference of nz, u_cmd and eta within ADAPTUNE_NATIVE_TOL (default 1e-9) times
#     max(1, |value|), plus one unit of the written value's 10th digit (g, and the units of u_cmd
#     and eta),
#   - at full precision, relative to the default build's within the same tolerance: the tuning
#     cost J (`cost`), and bench's checksum (the final nz of 8 runs) of the single-run kernel
#     and of 4 lanes, without and with a pure delay of 0.1 s (the tied and untied kernels).
# It prints every difference, and both builds' single-run times pinned to one CPU, for reading.
set -euo pipefail
cd "$(dirname "$0")/.."
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
tol="${ADAPTUNE_NATIVE_TOL:-1e-9}"
bash scripts/build.sh >&2
cmake -S . -B build-native -DCMAKE_BUILD_TYPE=Release -DADAPTUNE_NATIVE=ON -DADAPTUNE_PYTHON=OFF \
  -DBUILD_TESTING=OFF >/dev/null
cmake --build build-native -j"$(nproc)" --target adaptune
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# A command whose stdout goes to $1 and whose stderr is shown only if it fails.
run_to() {
  local to="$1"
  shift
  "$@" >"$to" 2>"$out/stderr" || {
    cat "$out/stderr" >&2
    echo "native: failed: $*" >&2
    exit 1
  }
}

# Every controller bench runs (its --controller's choices).
controllers=$(build/bin/adaptune bench --help | sed -n 's/.*one of {\(.*\)}.*/\1/p' | tr -d ,)
[[ -n "$controllers" ]] || {
  echo "native: bench --help names no controllers" >&2
  exit 1
}
for c in $controllers; do
  for b in build build-native; do
    run_to /dev/null "$b/bin/adaptune" simulate --controller "$c" --quiet --out "$out/$b-$c"
    for tau in 0 0.1; do
      for batch in 1 4; do
        run_to "$out/$b-$c-bench-$tau-$batch.json" "$b/bin/adaptune" bench --controller "$c" \
          --runs 8 --batch "$batch" --set "input.tau=$tau"
      done
    done
    if [[ "$c" != desired ]]; then
      run_to /dev/null "$b/bin/adaptune" cost --controller "$c" --quiet --out "$out/$b-$c-cost"
    fi
  done
done
python3 - "$out" "$tol" $controllers <<'PY'
import csv, json, os, sys
out, tol, controllers = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
def columns(path):
    with open(path) as f:
        rows = [r for r in csv.reader(l for l in f if not l.startswith("#"))]
    head = rows[0]
    return {h: [float(r[i]) for r in rows[1:]] for i, h in enumerate(head)}
def cost_j(path):
    j = json.load(open(path))["J"]
    if not isinstance(j, (int, float)):
        sys.exit(f"native: {path}: J is not a number")
    return j
failed = False
for c in controllers:
    a = columns(os.path.join(out, "build-" + c, "timeseries.csv"))
    b = columns(os.path.join(out, "build-native-" + c, "timeseries.csv"))
    diffs, over = {}, {}
    for col in ("nz", "u_cmd", "eta"):
        if col in a:
            if len(a[col]) != len(b[col]):
                print(f"native: {c} {col}: {len(b[col])} samples, the default build's {len(a[col])}")
                failed = True
                continue
            # The tolerance relative to max(1, |x|), plus one unit of x's 10th written digit.
            diffs[col] = max(abs(x - y) for x, y in zip(a[col], b[col]))
            over[col] = any(not abs(x - y) <= tol * max(1.0, abs(x)) + 1e-9 * abs(x)
                            for x, y in zip(a[col], b[col]))
    line = ", ".join(f"max |d {k}| = {v:.3g}" for k, v in diffs.items())
    bad = [k for k in diffs if over[k]]
    if c != "desired":
        ja = cost_j(os.path.join(out, "build-" + c + "-cost", "cost.json"))
        jb = cost_j(os.path.join(out, "build-native-" + c + "-cost", "cost.json"))
        rel = abs(ja - jb) / abs(ja)
        line += f", J {jb!r} against {ja!r} (relative {rel:.3g})"
        if not rel <= tol:
            bad.append("J")
    for tau in ("0", "0.1"):
        for batch in ("1", "4"):
            name = f"bench-{tau}-{batch}.json"
            ca = json.load(open(os.path.join(out, f"build-{c}-{name}")))["checksum"]
            cb = json.load(open(os.path.join(out, f"build-native-{c}-{name}")))["checksum"]
            rel = abs(ca - cb) / max(abs(ca), 1e-300)
            line += f", checksum tau {tau} batch {batch} relative {rel:.3g}"
            if not rel <= tol:
                bad.append(f"checksum tau {tau} batch {batch}")
    print(f"native: {c}: {line}" + (f"; over {tol:g}: {', '.join(bad)}" if bad else ""))
    failed = failed or bool(bad)
if failed:
    print(f"native: the -march=native build is further than {tol:g} from the default build",
          file=sys.stderr)
    sys.exit(1)
PY
# For reading, not a check (a failure here does not fail the job): the last CPU this process
# may run on, as bench.sh picks it.
cpu=$(taskset -cp $$ 2>/dev/null | sed 's/.*: //' | tr ',' '\n' |
  awk -F- '{ print ($2 == "" ? $1 : $2) }' | tail -1) || true
for c in mrac l1; do
  for b in build build-native; do
    s=$(taskset -c "${cpu:-0}" "$b/bin/adaptune" bench --controller "$c" --runs 200 2>/dev/null |
      python3 -c 'import json, sys; print("%.3f" % (1e3 * json.load(sys.stdin)["seconds_per_run"]))') ||
      s="(not measured)"
    echo "native: $c single run, $b: $s ms (one measurement, for reading)"
  done
done
