#!/usr/bin/env bash
# One set-up path for a fresh Debian 12 machine (run as root) or a developer's
# checkout: Debian packages, the tools' Python virtual environment, the CMake
# build.  Idempotent: each step is skipped when it is already done.
#   bash scripts/setup.sh            # everything
#   BUILD_DIR=... BUILD_TYPE=... bash scripts/setup.sh
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
BUILD_TYPE="${BUILD_TYPE:-Release}"
VENV="${VENV:-$ROOT/.venv}"
JOBS="${JOBS:-$(nproc)}"

log() { printf '[setup] %s\n' "$*" >&2; }

# A full disk stops set-up before an install, naming the folder (need_space).
# shellcheck source=scripts/need_space.sh
. "$ROOT/scripts/need_space.sh"

# --- Debian packages ---------------------------------------------------------
APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev liblcm-dev liblcm-bin libglib2.0-dev
  liburdfdom-dev libbullet-dev libyaml-cpp-dev libassimp-dev
  libgtest-dev libbenchmark-dev valgrind
  python3 python3-venv python3-dev
  iproute2 util-linux ccache nftables libssl-dev clang-format
)
missing=()
for p in "${APT_PACKAGES[@]}"; do
  dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null | grep -qx installed || missing+=("$p")
done
if ((${#missing[@]})); then
  if [ "$(id -u)" -ne 0 ]; then
    log "missing Debian packages: ${missing[*]} (run as root, or install them)"; exit 1
  fi
  log "installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# --- Python virtual environment for the tools and test oracles ---------------
PY=/usr/bin/python3
[ -x "$PY" ] || PY="$(command -v python3)"
if [ ! -x "$VENV/bin/python" ]; then
  # Installed, it takes 1.3 GB (pin and its libraries, mujoco,
  # example-robot-data's 131 MB of robots), and pip unpacks each wheel in the
  # temporary folder first.
  need_space "$VENV" 1500 "a new Python environment" VENV=
  need_space "${TMPDIR:-/tmp}" 300 "pip's unpacking of the largest wheel" TMPDIR=
  log "creating virtual environment $VENV"
  "$PY" -m venv "$VENV"
fi
req="$ROOT/tools/requirements.txt"
stamp="$VENV/.contact-requirements.sha256"
want="$(cat "$req" "$ROOT/tools/pyproject.toml" | sha256sum | cut -d' ' -f1)"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  log "installing Python packages (tools/requirements.txt)"
  "$VENV/bin/python" -m pip install -q --upgrade pip
  "$VENV/bin/python" -m pip install -q -r "$req"
  "$VENV/bin/python" -m pip install -q --no-deps -e "$ROOT/tools"
  echo "$want" > "$stamp"
fi

# contact-sim's C++ plant (contact_tools/fastplant.cpp against the pin wheel's
# Pinocchio), compiled once into ~/.cache/contact_tools (about two minutes; a
# no-op when cached for this source and pin version).
log "contact-sim's C++ plant"
"$VENV/bin/python" -m contact_tools.fastplant >/dev/null

# --- C++ build (also generates the LCM bindings) ------------------------------
if [ ! -f "$BUILD_DIR/CMakeCache.txt" ]; then
  # A Release build takes about 40 MB; one with debug information far more
  # (scripts/test_sanitizers.sh's RelWithDebInfo build: 2.0 GB); ccache keeps
  # a compressed copy of the objects besides, within its size limit.
  build_mb=200
  case "$BUILD_TYPE" in *Deb*) build_mb=2500 ;; esac
  need_space "$BUILD_DIR" "$build_mb" "a new $BUILD_TYPE build folder" BUILD_DIR=
  log "configuring $BUILD_DIR ($BUILD_TYPE)"
  launcher=()
  # ccache (when installed) keeps object files across build folders and clones.
  command -v ccache >/dev/null && launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
  cmake -S "$ROOT" -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="$BUILD_TYPE" \
    -DCONTACT_PYTHON="$VENV/bin/python" "${launcher[@]}" ${CMAKE_EXTRA_ARGS:-} >/dev/null
fi
log "building"
export CCACHE_BASEDIR="$ROOT"
cmake --build "$BUILD_DIR" -j "$JOBS"

# The generated Python LCM types live in the build tree; make them importable.
site="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
echo "$BUILD_DIR/lcm_py" > "$site/contact_lcm_types.pth"
log "ready: build in $BUILD_DIR, tools in $VENV"
