#!/usr/bin/env bash
# The README's main command: installs the dependencies, builds adaptune (Release) and runs the
# paper case with the quick profile (about 70 s on 2 cores: 4 controllers x 2 seeds) into results/paper-quick/.
# Open results/paper-quick/report.html (or report.md). For the paper-sized run:
#   build/bin/adaptune reproduce --config configs/paper.json --profile full --out results/paper-full
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
build/bin/adaptune reproduce --config configs/paper.json --profile quick --out results/paper-quick "$@"
