#!/usr/bin/env bash
# The MPI job (.ci/run runs it after the normal suite): adaptune built with
# -DADAPTUNE_WITH_MPI=ON (Debian's Open MPI) in build-mpi/, and its MPI tests (tests/mpi/)
# run with mpirun on localhost: np 1, 2 and 3, oversubscribed, a killed rank and a resumed run.
# The plain build (build/) stays the default; this one adds only the MPI launcher.
set -euo pipefail
cd "$(dirname "$0")/.."
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
bash scripts/install-deps.sh
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
for p in libopenmpi-dev openmpi-bin; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" ||
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "$p"
done
cmake -S . -B build-mpi -DCMAKE_BUILD_TYPE=Release -DADAPTUNE_WITH_MPI=ON >/dev/null
cmake --build build-mpi -j"$(nproc)" --target adaptune
# Open MPI refuses root without these (CI runs as root) and more ranks than cores without
# --oversubscribe (the tests pass it).
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
ctest --test-dir build-mpi --output-on-failure -R '^Mpi\.' --timeout 900
