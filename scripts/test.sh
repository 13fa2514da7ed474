#!/usr/bin/env bash
# The whole test suite: set-up (idempotent), lint, ctest, ctest under ASan + UBSan, pytest,
# fuzzing. Fails on any failure. Fuzzing here is seeded and capped at DUALASM_FUZZ_RUNS
# executions per harness (default 5000; DUALASM_FUZZ_SECONDS, default 60, caps the time), so
# the same commit fuzzes the same inputs on every machine; scripts/fuzz.sh runs longer ones.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
VENV=${DUALASM_VENV:-.venv}
export PATH="$PWD/$VENV/bin:$PATH"
export DUALASM_REQUIRE_POSTGRES=1  # the PostgreSQL tests must run here, not skip
echo "== lint"
scripts/lint.sh
echo "== ctest"
ctest --test-dir build/py --output-on-failure -j2
echo "== ctest (ASan + UBSan)"
scripts/sanitize.sh
echo "== pytest"
python -m pytest tests/python "$@"
echo "== fuzz"
DUALASM_FUZZ_RUNS=${DUALASM_FUZZ_RUNS:-5000} scripts/fuzz.sh "${DUALASM_FUZZ_SECONDS:-60}"
