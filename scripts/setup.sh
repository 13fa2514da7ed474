#!/usr/bin/env bash
# Installs what dualasm needs on Debian 12 and builds it into ./.venv. Idempotent.
#   scripts/setup.sh          what `dualasm demo` needs: build + runtime packages only
#   scripts/setup.sh --test   also the test and benchmark extras, GL/Chromium, the ctest build
# Env: DUALASM_VENV (default .venv), PYTHON (default python3), DUALASM_SKIP_APT=1 to skip apt-get.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=runtime
[ "${1:-}" = "--test" ] && mode=test

# To build and run the C++ core.
APT_RUNTIME=(build-essential pkg-config
  libeigen3-dev liborocos-kdl-dev liburdfdom-dev libtinyxml-dev libconsole-bridge-dev libfcl-dev
  libompl-dev libassimp-dev nlohmann-json3-dev
  libboost-serialization-dev libboost-filesystem-dev libboost-system-dev)
# For ctest, lint and the reference renderers / browser tests.
APT_TEST=(libgtest-dev clang-format postgresql
  libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri chromium chromium-driver)

VENV=${DUALASM_VENV:-.venv}
PY=${PYTHON:-python3}

apt_packages=("${APT_RUNTIME[@]}")
[ "$mode" = test ] && apt_packages+=("${APT_TEST[@]}")
# Debian's own python3 needs python3-venv for `-m venv`; other Pythons (pyenv) bring it.
if [ ! -x "$VENV/bin/python" ] && ! "$PY" -c 'import ensurepip, venv' 2>/dev/null; then
  apt_packages+=(python3-venv)
fi

missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ] && [ "${DUALASM_SKIP_APT:-0}" != 1 ]; then
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo="sudo"
  echo "setup: apt-get install ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
fi

if [ ! -x "$VENV/bin/python" ]; then
  echo "setup: creating $VENV"
  "$PY" -m venv "$VENV"
fi
VPY="$VENV/bin/python"
pip() { "$VPY" -m pip --disable-pip-version-check -q "$@"; }

pip install --upgrade pip
# Third-party packages the ordinary way: each sdist builds in its own isolated environment.
extras=()
[ "$mode" = test ] && extras=(test bench)
mapfile -t reqs < <("$VPY" scripts/requirements.py "${extras[@]}")
echo "setup: pip install ${#reqs[@]} requirements (${extras[*]:-runtime})"
pip install "scikit-build-core>=0.10" "pybind11>=2.12" ninja cmake "${reqs[@]}"

# dualasm itself without isolation, so build/py is kept and rebuilds are incremental.
# The ctest build is switched on by --test and then stays on in build/py's cache.
defines=()
[ "$mode" = test ] && defines=(-Ccmake.define.DUALASM_BUILD_TESTS=ON)
echo "setup: building dualasm into build/py"
pip install --no-build-isolation --no-deps -Cbuild-dir=build/py "${defines[@]}" .
pip check >/dev/null || { pip check; exit 1; }
echo "setup: done ($("$VPY" -c 'import dualasm; print("dualasm", dualasm.__version__)'))"
