#!/bin/sh
# Regenerate the golden replay data (run by hand, on purpose, after a change
# that is meant to alter the estimates; review the new estimates first):
#   tests/data/golden_in.lcmlog   simulator output for golden_link6.yaml
#   tests/data/golden_out.lcmlog  contactd --replay of it (outputs only)
# Usage: tests/data/make_golden.sh [--output-only]   (keep golden_in, redo golden_out)
# Environment: BUILD_DIR (default build), PYTHON (the tools' venv python).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${BUILD_DIR:-$root/build}
python=${PYTHON:-$root/.venv/bin/python}
if [ "${1:-}" != "--output-only" ]; then
  PYTHONPATH="$root/tools:$build/lcm_py" "$python" -m contact_tools.sim "$here/golden_link6.yaml" \
    --output "$here/golden_in.lcmlog" --quiet
fi
"$build/daemon/contactd" --config "$root/config/lwr4plus.yaml" --replay "$here/golden_in.lcmlog" \
  --output "$here/golden_out.lcmlog" --no-copy-input --force
ls -l "$here/golden_in.lcmlog" "$here/golden_out.lcmlog"
