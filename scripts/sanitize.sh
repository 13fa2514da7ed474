#!/usr/bin/env bash
# The C++ suite under AddressSanitizer + UndefinedBehaviorSanitizer (+ LeakSanitizer, part of
# ASan on Linux), halting on the first error: a plain CMake build (no Python module) in build/asan.
#   scripts/sanitize.sh [extra ctest arguments]
# Env: DUALASM_SANITIZE (default address,undefined), JOBS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${DUALASM_VENV:-.venv}
[ -x "$VENV/bin/cmake" ] && export PATH="$PWD/$VENV/bin:$PATH"  # cmake, ninja from the venv
JOBS=${JOBS:-2}
export ASAN_OPTIONS=detect_leaks=1:halt_on_error=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
# Builds also run the tests (gtest_discover_tests lists them), so the options are set first.
start=$SECONDS
cmake -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=Release -DDUALASM_BUILD_PYTHON=OFF \
  -DDUALASM_BUILD_TESTS=ON -DDUALASM_SANITIZE="${DUALASM_SANITIZE:-address,undefined}" >/dev/null
cmake --build build/asan -j"$JOBS"
built=$SECONDS
# Left out here (all run in the normal ctest):
# - consumer_build_and_run, example_cell_controller configure and build a separate project
#   against the *installed* wheel package (find_package(dualasm) via `python -m dualasm
#   cmake-dir`): they would test that Release build, not this one, and need the Python package
#   this build does not make.
# - CollisionMesh.Builds10kTrianglesQuickly asserts a build time (< 0.5 s) that ASan's ~3x
#   slowdown breaks: it tests speed, not memory safety.
skip='^(consumer_build_and_run|example_cell_controller|CollisionMesh.Builds10kTrianglesQuickly)$'
ctest --test-dir build/asan --output-on-failure -j"$JOBS" -E "$skip" "$@"
echo "sanitize: build $((built - start)) s, ctest $((SECONDS - built)) s"
