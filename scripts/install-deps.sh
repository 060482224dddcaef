#!/usr/bin/env bash
# Installs every Debian package adaptune needs to build, test and draw figures.
# Idempotent; run as root (or with sudo available).
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PKGS=(build-essential cmake libeigen3-dev libnlopt-cxx-dev libtbb-dev nlohmann-json3-dev
      libcli11-dev ccache libgtest-dev libgmock-dev libbenchmark-dev gnuplot-nox clang-format
      pkgconf pybind11-dev python3-pybind11 python3-dev python3-numpy python3-pytest
      python3-matplotlib)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${ADAPTUNE_WITH_BROWSER:-0}" = "1" ]; then
  dpkg-query -W -f='${Status}' chromium 2>/dev/null | grep -q "install ok installed" || missing+=(chromium)
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
if [ ${#missing[@]} -gt 0 ]; then
  $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
