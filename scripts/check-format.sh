#!/usr/bin/env bash
# Checks that every C++ file follows .clang-format (clang-format 14, Debian's). Run by
# scripts/run-tests.sh, so CI keeps the tree formatted. `bash scripts/check-format.sh --fix`
# formats the files in place instead.
set -euo pipefail
cd "$(dirname "$0")/.."
mapfile -t files < <(git ls-files '*.h' '*.cpp')
if [ "${1:-}" = --fix ]; then
  clang-format -i "${files[@]}"
  exit 0
fi
if ! clang-format --dry-run --Werror "${files[@]}" 2>/tmp/check-format.$$; then
  grep -E '^[^ ].*(warning|error):' /tmp/check-format.$$ | cut -d: -f1 | sort -u | sed 's/^/check-format: not formatted: /'
  rm -f /tmp/check-format.$$
  echo "check-format: run 'bash scripts/check-format.sh --fix' (clang-format $(clang-format --version | grep -oE '[0-9]+\.[0-9.]+' | head -1))"
  exit 1
fi
rm -f /tmp/check-format.$$
echo "check-format: ${#files[@]} files follow .clang-format"
