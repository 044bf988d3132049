#!/bin/sh
# Golden replay: tests/data/golden_in.lcmlog through `contactd --replay` must
# give tests/data/golden_out.lcmlog field by field (1e-9), and two runs must
# give byte-identical logs.  Usage: test_golden.sh CONTACTD LCMLOG_TOOL SOURCE_DIR WORK_DIR
set -eu
contactd=$1 tool=$2 src=$3 work=$4
rm -rf "$work" && mkdir -p "$work"  # replay refuses to overwrite without --force
cfg="$src/config/lwr4plus.yaml"
in="$src/tests/data/golden_in.lcmlog"
"$contactd" --config "$cfg" --replay "$in" --output "$work/run1.lcmlog" --quiet
"$contactd" --config "$cfg" --replay "$in" --output "$work/run2.lcmlog" --quiet
if ! cmp "$work/run1.lcmlog" "$work/run2.lcmlog"; then
  echo "FAIL: two replays of the same input differ"
  exit 1
fi
echo "ok: two replays are byte-identical ($(wc -c <"$work/run1.lcmlog") bytes)"
"$contactd" --config "$cfg" --replay "$in" --output "$work/outputs.lcmlog" --no-copy-input --quiet
# The copy holds the same outputs as the outputs-only log.
"$tool" compare "$work/outputs.lcmlog" "$work/run1.lcmlog" --tol 0
if ! "$tool" compare "$src/tests/data/golden_out.lcmlog" "$work/outputs.lcmlog" --tol 1e-9; then
  echo "FAIL: the estimates differ from tests/data/golden_out.lcmlog; if the change is intended,"
  echo "      review it and regenerate with tests/data/make_golden.sh --output-only"
  exit 1
fi
