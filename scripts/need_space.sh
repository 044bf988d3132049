# shellcheck shell=bash
# Sourced by scripts/setup.sh.  A full disk stops set-up before an install,
# with the folder and the figures, rather than halfway through it with pip's
# or the compiler's own error (the CI run that ran out of space: Errno 28).
#   need_space FOLDER MEGABYTES WHAT [VARIABLE]
# FOLDER need not exist yet (its nearest existing parent is measured);
# VARIABLE names the setting that moves it (VENV=, BUILD_DIR=, TMPDIR=).
# Exits the calling shell with status 1 when fewer MEGABYTES are free.
need_space() {
  local dir="$1" want="$2" what="$3" at free
  at="$dir"
  while [ ! -e "$at" ]; do at="$(dirname "$at")"; done
  free="$(df -Pm "$at" | awk 'NR == 2 { print $4 }')"
  if [ -n "$free" ] && [ "$free" -lt "$want" ]; then
    printf '[setup] %s\n' "only $free MB free on the disk of $dir (df $at); $what needs about $want MB. Free some space, or point ${4:-it} at another disk." >&2
    exit 1
  fi
}
