#!/usr/bin/env bash
# Runs each atheris harness in tests/fuzz for SECONDS (default 60) from its seed corpus in
# tests/fuzz/corpus/<name>/, and fails if any finds something: an exception other than
# dualasm.InputError, a crash, a hang (-timeout s on one input) or more than -rss_limit_mb.
#   scripts/fuzz.sh [SECONDS] [HARNESS...]     e.g. scripts/fuzz.sh 1800 mesh urdf
# DUALASM_FUZZ_SEED (default 1) seeds libFuzzer's mutations and DUALASM_FUZZ_RUNS caps the
# executions per harness (default: no cap, SECONDS decides): with both, a run replays the same
# inputs wherever it runs, so CI fails only on what a developer's run of the same commit finds.
# New inputs go to build/fuzz/corpus/<name>/ (kept between runs, not committed); findings
# to build/fuzz/findings/<name>-crash-... (copy a reproducer to tests/fuzz/findings/).
# DUALASM_FUZZ_DIR replaces build/fuzz (two long runs at once each need their own).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${DUALASM_VENV:-.venv}
[ -x "$VENV/bin/python" ] && export PATH="$PWD/$VENV/bin:$PATH"
seconds=${1:-60}
shift || true
harnesses=("$@")
[ ${#harnesses[@]} -eq 0 ] && harnesses=(task mesh urdf srdf hand plan grasp_db)
work=${DUALASM_FUZZ_DIR:-build/fuzz}
mkdir -p "$work/findings" "$work/tmp"
export TMPDIR="$PWD/$work/tmp"  # the harnesses' temporary folders (libFuzzer exits, no cleanup)
failed=()
for h in "${harnesses[@]}"; do
  mkdir -p "$work/corpus/$h"
  log="$work/$h.log"
  echo "fuzz: $h for ${seconds} s"
  rc=0
  python "tests/fuzz/fuzz_$h.py" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -seed="${DUALASM_FUZZ_SEED:-1}" -runs="${DUALASM_FUZZ_RUNS:--1}" \
    -print_final_stats=1 -artifact_prefix="$work/findings/$h-" \
    "$work/corpus/$h" "tests/fuzz/corpus/$h" >"$log" 2>&1 || rc=$?
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 || true)
  if [ "$rc" -ne 0 ]; then
    failed+=("$h")
    echo "fuzz: $h FAILED (exit $rc) after ${runs:-?} executions; the end of $log:"
    tail -n 40 "$log"
  else
    echo "fuzz: $h ok, ${runs:-?} executions${cov:+, $cov}"
  fi
  rm -rf "${TMPDIR:?}"/*
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: findings in ${failed[*]} (reproducers in $work/findings/)"
  exit 1
fi
