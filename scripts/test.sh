#!/usr/bin/env bash
# The whole test suite: set-up (idempotent), lint, ctest, ctest under ASan + UBSan, pytest,
# fuzzing. Fails on any failure. DUALASM_FUZZ_SECONDS: per fuzz harness (default 30).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
VENV=${DUALASM_VENV:-.venv}
export PATH="$PWD/$VENV/bin:$PATH"
echo "== lint"
scripts/lint.sh
echo "== ctest"
ctest --test-dir build/py --output-on-failure -j2
echo "== ctest (ASan + UBSan)"
scripts/sanitize.sh
echo "== pytest"
python -m pytest tests/python "$@"
echo "== fuzz"
scripts/fuzz.sh "${DUALASM_FUZZ_SECONDS:-30}"
