#!/usr/bin/env bash
# Style checks CI runs: ruff (lint + format) on Python, clang-format on C++.
set -euo pipefail
cd "$(dirname "$0")/.."
dirs=()
for d in python tests bench tools examples scripts; do [ -d "$d" ] && dirs+=("$d"); done
ruff check "${dirs[@]}"
ruff format --check "${dirs[@]}"
mapfile -t files < <(git ls-files '*.h' '*.cpp')
if [ ${#files[@]} -gt 0 ]; then
  clang-format --dry-run --Werror "${files[@]}"
  echo "clang-format: ${#files[@]} files clean"
fi
