#!/usr/bin/env bash
# Installs every build, test and tooling dependency of cotrans from Debian 12 packages.
# Used by both README quick-start commands and by .ci/run. Idempotent; run as root.
set -euo pipefail
PKGS=(
  build-essential cmake ninja-build git pkg-config
  libeigen3-dev libyaml-cpp-dev libcli11-dev libfmt-dev nlohmann-json3-dev
  libboost-dev libmatio-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  python3-numpy python3-matplotlib
  python3-dev pybind11-dev python3-pybind11 python3-pytest python3-pandas python3-distributed
  chromium
)
# The HTML report's front end is built with node/npm (report/CMakeLists.txt), usually present
# already; chromium above runs its browser test.
if ! command -v node >/dev/null || ! command -v npm >/dev/null; then PKGS+=(nodejs npm); fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
fi
