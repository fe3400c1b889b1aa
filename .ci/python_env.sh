# Sourced: create (once) and activate the project's Python venv at $F1OPE_VENV (default
# $F1OPE_ROOT/.venv) with the pinned test dependencies of python/requirements-test.txt.
set -euo pipefail
F1OPE_ROOT="${F1OPE_ROOT:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
F1OPE_VENV="${F1OPE_VENV:-$F1OPE_ROOT/.venv}"
f1ope_python_env() {
  # venv/ensurepip to create the venv, Python.h to build the extension module (python/).
  if ! python3 -c 'import venv, ensurepip, os, sysconfig
assert os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))' 2>/dev/null; then
    local sudo=""; [ "$(id -u)" -ne 0 ] && sudo="sudo"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends python3-venv python3-dev
  fi
  local req="$F1OPE_ROOT/python/requirements-test.txt"
  local stamp="$F1OPE_VENV/.requirements.sha256"
  if [ ! -x "$F1OPE_VENV/bin/python" ]; then python3 -m venv "$F1OPE_VENV"; fi
  if [ ! -f "$stamp" ] || ! sha256sum --status -c "$stamp" 2>/dev/null; then
    "$F1OPE_VENV/bin/python" -m pip install -q --upgrade pip
    "$F1OPE_VENV/bin/python" -m pip install -q -r "$req"
    sha256sum "$req" > "$stamp"
  fi
  # shellcheck disable=SC1091
  source "$F1OPE_VENV/bin/activate"
}
