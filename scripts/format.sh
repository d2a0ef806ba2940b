#!/usr/bin/env bash
# Formats the C++ sources (native/, tests/cpp/) by .clang-format. With --check it changes
# nothing and fails when a file is not formatted (scripts/test.sh runs it so).
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files -- 'native/*.h' 'native/*.cpp' 'tests/cpp/*.h' 'tests/cpp/*.cpp')
if [ "${1:-}" = "--check" ]; then
  clang-format --dry-run --Werror "${files[@]}"
  echo "format: ${#files[@]} files formatted"
else
  clang-format -i "${files[@]}"
fi
