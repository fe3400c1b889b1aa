# Shared by .ci/main and .ci/test: install missing Debian packages (idempotent), configure and
# build with Ninja. Sourced, not executed.
set -euo pipefail
F1OPE_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
F1OPE_BUILD="${F1OPE_BUILD:-$F1OPE_ROOT/build}"
F1OPE_PACKAGES=(cmake ninja-build g++ pkg-config libeigen3-dev libopencv-dev
  libyaml-cpp-dev libgtest-dev libgmock-dev libbenchmark-dev libcli11-dev
  nlohmann-json3-dev libhdf5-dev ccache)

f1ope_install_packages() {
  local missing=()
  for p in "${F1OPE_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "f1ope: installing ${missing[*]}"
    local sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}

# f1ope_build [TARGET...]: configure, then build the given targets (default: everything).
f1ope_build() {
  local launcher=()
  # A compiler cache, when installed, makes rebuilds of unchanged sources (other clones too) free.
  if command -v ccache >/dev/null 2>&1; then
    export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$F1OPE_ROOT}"
    launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
  fi
  cmake -S "$F1OPE_ROOT" -B "$F1OPE_BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" ${F1OPE_CMAKE_ARGS:-}
  if [ $# -gt 0 ]; then
    cmake --build "$F1OPE_BUILD" -j "$(nproc)" --target "$@"
  else
    cmake --build "$F1OPE_BUILD" -j "$(nproc)"
  fi
}
