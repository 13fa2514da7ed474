#!/usr/bin/env bash
# The whole test suite: set-up (idempotent), lint, ctest, pytest. Fails on any failure.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
VENV=${DUALASM_VENV:-.venv}
export PATH="$PWD/$VENV/bin:$PATH"
echo "== lint"
scripts/lint.sh
echo "== ctest"
ctest --test-dir build/py --output-on-failure -j2
echo "== pytest"
python -m pytest tests/python "$@"
