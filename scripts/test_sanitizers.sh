#!/usr/bin/env bash
# Every test again, built with AddressSanitizer and UndefinedBehaviorSanitizer
# in build-asan/ (benchmarks off).  A sanitizer finding makes its test fail:
# ASan aborts, UBSan does not recover, LeakSanitizer reports leaks at exit.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export BUILD_DIR="${ASAN_BUILD_DIR:-$ROOT/build-asan}"
export BUILD_TYPE=RelWithDebInfo
export CMAKE_EXTRA_ARGS="-DCONTACT_SANITIZE=ON -DCONTACT_BUILD_BENCH=OFF"
export ASAN_OPTIONS="${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1:strict_string_checks=1:check_initialization_order=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$ROOT/tests/lsan.supp:print_suppressions=0}"
exec bash "$ROOT/scripts/test.sh" "$@"
