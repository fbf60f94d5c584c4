#!/usr/bin/env bash
# Installs the Debian packages uavkf needs, only when some are missing.
# Idempotent and silent when everything is present; uses sudo when not root.
set -euo pipefail

packages=(
  cmake make ninja-build g++ pkg-config
  clang libclang-rt-14-dev   # the sanitized build of make test (clang's ASan/UBSan runtime)
  clang-format         # the layout check (.clang-format) of make test
  libeigen3-dev        # linear algebra, fixed-size and dynamic (Eigen 3.4)
  libboost-dev         # Boost.Math: the tests' reference for the header-only chi-square
  libgtest-dev libgmock-dev   # unit tests
  libbenchmark-dev     # make bench
  libcli11-dev         # command line
  libfmt-dev           # tables and messages
  nlohmann-json3-dev   # --json output
  libtomlplusplus-dev  # scenario files (TOML)
  libhdf5-dev          # the BROAD attitude dataset (HDF5)
  python3-dev pybind11-dev python3-numpy   # the Python module (built for /usr/bin/python3)
  python3-matplotlib   # the report's plots
  python3-pytest       # the Python tests
  chromium             # the report test renders the page headless
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "uavkf: installing missing Debian packages: ${missing[*]}"
sudo_cmd=()
if [ "$(id -u)" -ne 0 ]; then sudo_cmd=(sudo); fi
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
