#!/usr/bin/env bash
# The habits that keep the tree in order, in one command (CI runs it):
#   - clang-format: every C++ file formatted by .clang-format;
#   - ruff: lint and format of all Python by the root pyproject.toml;
#   - the parameter drift test: config/lwr4plus.yaml and README's
#     configuration section equal what the parameter table generates;
#   - duplicates (where the command exists): repeated code, listed, not fatal;
#   - with --tidy: clang-tidy (.clang-tidy) over core/src and daemon/src,
#     listed, not fatal (slow: minutes).
# Needs the build (scripts/setup.sh) for contactd and compile_commands.json.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
VENV="${VENV:-$ROOT/.venv}"
cd "$ROOT"
failures=0
step() { printf '[check] %s\n' "$*"; }
bad() { printf '[check] FAIL: %s\n' "$*"; failures=$((failures + 1)); }

step "clang-format"
if command -v clang-format >/dev/null; then
  mapfile -t cxx < <(git ls-files '*.cpp' '*.hpp' '*.h')
  clang-format --dry-run -Werror "${cxx[@]}" >/tmp/check-format.$$ 2>&1 || { head -40 /tmp/check-format.$$; bad "clang-format (run: clang-format -i FILES)"; }
  rm -f /tmp/check-format.$$
else
  bad "clang-format is not installed (apt-get install clang-format)"
fi

step "ruff"
if [ -x "$VENV/bin/ruff" ]; then
  "$VENV/bin/ruff" check . || bad "ruff check"
  "$VENV/bin/ruff" format --check . || bad "ruff format (run: .venv/bin/ruff format .)"
else
  bad "ruff is not installed in $VENV (scripts/setup.sh installs it)"
fi

step "parameter drift"
ctest --test-dir "$BUILD_DIR" -R '^daemon_parameters$' --output-on-failure >/tmp/check-drift.$$ 2>&1 || { tail -40 /tmp/check-drift.$$; bad "config/README drift from the parameter table"; }
grep -q "1 tests passed\|100% tests passed" /tmp/check-drift.$$ || bad "the drift test did not run"
rm -f /tmp/check-drift.$$

if command -v duplicates >/dev/null; then
  step "duplicates (listed, not fatal)"
  duplicates --most 12 --seconds 30 || true
fi

if [ "${1:-}" = "--tidy" ]; then
  step "clang-tidy (listed, not fatal)"
  mapfile -t srcs < <(git ls-files 'core/src/*.cpp' 'daemon/src/*.cpp')
  clang-tidy -p "$BUILD_DIR" --quiet "${srcs[@]}" 2>/dev/null | grep -E "warning:|error:" | sort | uniq -c | sort -rn | head -60 || true
fi

if [ "$failures" -ne 0 ]; then
  step "$failures check(s) failed"
  exit 1
fi
step "clean"
