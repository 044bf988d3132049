#!/usr/bin/env bash
# The main job: sets everything up (scripts/setup.sh), then simulates the
# paper's two contact scenarios and the contact-free run on the LWR4+, runs
# them through contactd (replay; add --live for LCM udpm in real time),
# writes the figures and the evaluation table to out/demo/ and prints the table.
#   bash scripts/demo.sh [--live] [--out DIR]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/scripts/setup.sh"
exec "${VENV:-$ROOT/.venv}/bin/contact-demo" "$@"
