#!/usr/bin/env bash
# The whole test suite: formatting and lint, C++ unit tests, the CMake package test, pytest by
# level (tests/unit, tests/integration, tests/acceptance).
# Run through `bash scripts/setup.sh test`, which installs and builds first.
#   --fast   the inner loop (under a minute): lint, then the Python unit tests only.
# Other arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH=$PWD/.venv/bin:$PATH

FAST=0
if [[ ${1:-} == --fast ]]; then
  FAST=1
  shift
fi

echo "== lint"
ruff check python tests benchmarks scripts
ruff format --check python tests benchmarks scripts
mapfile -t cxx < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || find cpp python -name '*.[ch]pp')
clang-format --dry-run -Werror "${cxx[@]}"

if [[ $FAST == 1 ]]; then
  echo "== Python unit tests (fast)"
  exec pytest -q -m unit tests/unit "$@"
fi

echo "== C++ unit tests"
ctest --test-dir build/py/cpp --output-on-failure -j "$(nproc)"

echo "== Python tests"
pytest -q "$@"
