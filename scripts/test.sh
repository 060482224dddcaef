#!/usr/bin/env bash
# Sets up, builds and runs the whole test suite (the README's test command, and CI's).
# ADAPTUNE_PROFILE=ci (the default here) selects the reduced scientific profiles; the
# assertions are the same as in the full profile.
set -euo pipefail
cd "$(dirname "$0")/.."
ADAPTUNE_WITH_BROWSER=1 bash scripts/build.sh
export ADAPTUNE_PROFILE="${ADAPTUNE_PROFILE:-ci}"
ctest --test-dir build --output-on-failure -j"$(nproc)" --timeout 900
