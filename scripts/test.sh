#!/usr/bin/env bash
# The whole test suite: formatting and lint, C++ unit tests, the CMake package test, pytest.
# Run through `bash scripts/setup.sh test`, which installs and builds first.
set -euo pipefail
cd "$(dirname "$0")/.."
export PATH=$PWD/.venv/bin:$PATH

echo "== lint"
ruff check python tests benchmarks scripts
ruff format --check python tests benchmarks scripts
mapfile -t cxx < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || find cpp python -name '*.[ch]pp')
clang-format --dry-run -Werror "${cxx[@]}"

echo "== C++ unit tests"
ctest --test-dir build/py/cpp --output-on-failure -j "$(nproc)"

echo "== Python tests"
pytest -q "$@"
