#!/usr/bin/env bash
# Every benchmark of issue 13 in one run, each figure beside its baseline
# measured in the same run, in one table (and out/bench/summary.json).
#
#   bash bench/run_all.sh            # about 10-14 minutes on a 2-core machine
#
# Steps (raw outputs in $OUT, default out/bench):
#   1. build the benchmark targets (timed apart: the 15-minute budget is the
#      benchmarks', a fresh build of bench/pinocchio adds about 3 minutes once)
#   2. e2e latency over udpm: bench/bench_latency.sh $E2E_SECONDS (60 s per
#      responder at 1 kHz, contactd and the bare LCM echo in alternating blocks)
#   3. build/bench/bench_daemon --seconds $DAEMON_SECONDS (default 60, the
#      issue's; shorter is labelled in the table): the filter cycle beside the fixed-work
#      baseline of the same loop and the steal, cost against particle count,
#      against joint count (7 and the generated 12-joint arm)
#   4. replay speed: contactd --replay on the contact interval (2-10 s) of the
#      paper's link-6 scenario, $REPLAY_RUNS runs; beside it the same with
#      $BASELINE_CONTACTD (main's contactd at the issue's start) when given,
#      interleaved, else the baseline is left empty (say so)
#   5. contact-sim: bench/sim_speed.py (the C++ plant against the Python
#      reference plant, median of 3 runs each, same trajectories to 1e-9)
#   6. dynamics against Pinocchio: bench/run_dynamics_bench.sh (5 rounds)
#   7. accuracy benchmark wall time, single process: a reduced run
#      (accuracy.py --quick --sections paper random --jobs 1, labelled) as
#      it runs now (C++ plant, bulk log coding) and as at the issue's start
#      (--python-plant --reference-paths: the Python plant, logs written and
#      read through the generated LCM classes, a surface_probe process per
#      random point; the same contactd), and the
#      projection of both to the full run from its counts of simulations
#      and replays (the two plants agree to 1e-13, which the filter can
#      carry to a last digit of a table: the tables are not compared here)
# then bench/run_all_summary.py prints the table and writes summary.json.
#
# Environment: BUILD_DIR [<repo>/build], PYTHON [<repo>/.venv/bin/python,
# else /work/main/.venv/bin/python], OUT [<repo>/out/bench], E2E_SECONDS [60],
# DAEMON_SECONDS [60], REPLAY_RUNS [5], BASELINE_CONTACTD [empty],
# SKIP (space-separated step names to leave out: e2e daemon replay sim
# dynamics accuracy; their rows say "not run").
set -euo pipefail

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'
  exit 0
fi

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
OUT="${OUT:-$ROOT/out/bench}"
E2E_SECONDS="${E2E_SECONDS:-60}"
DAEMON_SECONDS="${DAEMON_SECONDS:-60}"
REPLAY_RUNS="${REPLAY_RUNS:-5}"
BASELINE_CONTACTD="${BASELINE_CONTACTD:-}"
SKIP=" ${SKIP:-} "
PYTHON="${PYTHON:-$ROOT/.venv/bin/python}"
[[ -x "$PYTHON" ]] || PYTHON=/work/main/.venv/bin/python
export PYTHONPATH="$ROOT/tools${PYTHONPATH:+:$PYTHONPATH}"
export CONTACT_BUILD_DIR="$BUILD_DIR"
export CONTACT_LCM_PY="${CONTACT_LCM_PY:-$BUILD_DIR/lcm_py}"
CONTACTD="$BUILD_DIR/daemon/contactd"

mkdir -p "$OUT"
rm -f "$OUT"/*.txt "$OUT"/*.json "$OUT"/*.stat
T0=$(date +%s)
stamp() { echo "== [$(($(date +%s) - T0)) s] $*"; }
skip() { [[ "$SKIP" == *" $1 "* ]]; }
cpu_line() { head -n 1 /proc/stat; }
# Step timings and steal: one line per step in steps.txt.
step_begin() { STEP_T=$(date +%s.%N); cpu_line >"$OUT/$1.stat0"; }
step_end() {
  cpu_line >"$OUT/$1.stat1"
  echo "$1 $(awk -v a="$STEP_T" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')" >>"$OUT/steps.txt"
}
: >"$OUT/steps.txt"

stamp "1. build ($BUILD_DIR)"
step_begin build
[[ -f "$BUILD_DIR/CMakeCache.txt" ]] || { echo "$0: $BUILD_DIR is not a configured build tree" >&2; exit 1; }
cmake --build "$BUILD_DIR" -j2 --target contactd bench_daemon bench_daemon_latency lcm_echo bench_dynamics_loop
"$PYTHON" -m contact_tools.fastplant >/dev/null
# bench/pinocchio, as run_dynamics_bench.sh configures it (it is then a no-op there).
PIN_PREFIX="$("$PYTHON" -c 'from contact_tools import fastplant; print(fastplant.pin_prefix())')"
GEN=()
[[ -f "$BUILD_DIR/bench-pinocchio/CMakeCache.txt" ]] || GEN=(-G Ninja)
cmake -S "$ROOT/bench/pinocchio" -B "$BUILD_DIR/bench-pinocchio" "${GEN[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$PIN_PREFIX" >/dev/null
cmake --build "$BUILD_DIR/bench-pinocchio" -j2
step_end build
T0=$(date +%s)  # the budget counts from here

if ! skip e2e; then
  stamp "2. e2e latency, $E2E_SECONDS s per responder"
  step_begin e2e
  mkdir -p "$OUT/e2e"
  OUT="$OUT/e2e" PYTHON="$PYTHON" BUILD_DIR="$BUILD_DIR" sh "$ROOT/bench/bench_latency.sh" "$E2E_SECONDS" | tee "$OUT/e2e.txt"
  cp "$OUT/e2e/latency.json" "$OUT/e2e.json"
  step_end e2e
fi

if ! skip daemon; then
  stamp "3. bench_daemon --seconds $DAEMON_SECONDS"
  step_begin daemon
  "$BUILD_DIR/bench/bench_daemon" --seconds "$DAEMON_SECONDS" | tee "$OUT/daemon.txt"
  step_end daemon
fi

if ! skip replay; then
  stamp "4. replay speed (paper link 6, contact interval 2-10 s, $REPLAY_RUNS runs)"
  step_begin replay
  LOG="$OUT/replay_in.lcmlog"
  "$PYTHON" - "$ROOT/config/scenarios/paper_link6.yaml" "$LOG" <<'EOF'
import sys
from contact_tools import sim
s = sim.build_simulation(sys.argv[1], duration=10.0)
sim.write_log(s, sys.argv[2], start=2.0)
EOF
  "$PYTHON" - "$LOG" "$OUT/replay_input.json" <<'EOF'
import json, sys
from contact_tools import logdata
d = logdata.read_log(sys.argv[1])
t = d.joint.utime
json.dump({"samples": int(len(t)), "data_s": float((t[-1] - t[0]) * 1e-6)}, open(sys.argv[2], "w"))
EOF
  : >"$OUT/replay.txt"
  # The baseline gets the shipped configuration less the keys it does not
  # know (each named): options added since are then at the baseline's own
  # behaviour, which is what it is compared as.
  BASE_CFG="$ROOT/config/lwr4plus.yaml"
  if [[ -n "$BASELINE_CONTACTD" ]]; then
    BASE_CFG="$ROOT/config/.run_all_baseline.yaml"
    "$BASELINE_CONTACTD" --print-parameters --format yaml >"$OUT/baseline_parameters.yaml"
    "$PYTHON" - "$ROOT/config/lwr4plus.yaml" "$OUT/baseline_parameters.yaml" "$BASE_CFG" <<'EOF'
import sys
import yaml
shipped = yaml.safe_load(open(sys.argv[1]))
known = yaml.safe_load(open(sys.argv[2]))
out = {}
for section, values in shipped.items():
    if section not in known:
        print(f"run_all: baseline: section {section} left out (unknown to it)", file=sys.stderr)
        continue
    if not isinstance(values, dict):
        out[section] = values
        continue
    out[section] = {}
    for key, value in values.items():
        if isinstance(known[section], dict) and key in known[section]:
            out[section][key] = value
        else:
            print(f"run_all: baseline: {section}.{key} = {value} left out (unknown to it)", file=sys.stderr)
yaml.safe_dump(out, open(sys.argv[3], "w"), sort_keys=False)
EOF
  fi
  for r in $(seq 1 "$REPLAY_RUNS"); do
    for who in new baseline; do
      bin="$CONTACTD"
      cfg="$ROOT/config/lwr4plus.yaml"
      if [[ $who == baseline ]]; then
        [[ -n "$BASELINE_CONTACTD" ]] || continue
        bin="$BASELINE_CONTACTD"
        cfg="$BASE_CFG"
      fi
      # The previous run's output goes first, outside the timing: renamed
      # over, its 8.7 MB would be freed by the kernel inside the replay's
      # time (7 ms here, measured with strace), a cost of the file system
      # and not of the replay, paid by both binaries alike.
      rm -f "$OUT/replay_out.lcmlog"
      a=$(date +%s.%N)
      "$bin" --config "$cfg" --replay "$LOG" --output "$OUT/replay_out.lcmlog" --force 2>"$OUT/replay_err.txt" ||
        { cat "$OUT/replay_err.txt" >&2; echo "run_all: replay failed: $bin" >&2; exit 1; }
      b=$(date +%s.%N)
      # contactd's own summary: the replay loop's time, start-up (model and
      # surfaces) excluded.
      loop=$(sed -n 's/.*events written[^;]*; \([0-9.]*\) s, .*/\1/p' "$OUT/replay_err.txt" | tail -1)
      [[ -n $loop ]] || { cat "$OUT/replay_err.txt" >&2; echo "run_all: no replay summary from $bin" >&2; exit 1; }
      echo "$who $r $(awk -v a="$a" -v b="$b" 'BEGIN { printf "%.4f", b - a }') $loop" | tee -a "$OUT/replay.txt"
    done
  done
  if [[ -n "$BASELINE_CONTACTD" ]]; then rm -f "$BASE_CFG"; fi
  "$PYTHON" - "$OUT/replay_out.lcmlog" "$OUT/replay_check.json" <<'EOF'
import json, sys
from contact_tools import logdata
d = logdata.read_log(sys.argv[1])
n = int(len(d.cpf.utime)) if d.cpf is not None else 0
json.dump({"filter_estimates": n}, open(sys.argv[2], "w"))
EOF
  rm -f "$LOG" "$OUT/replay_out.lcmlog" "$OUT/replay_err.txt"
  step_end replay
fi

if ! skip sim; then
  stamp "5. contact-sim speed"
  step_begin sim
  "$PYTHON" "$ROOT/bench/sim_speed.py" --runs 3 --json "$OUT/sim.json" | tee "$OUT/sim.txt"
  step_end sim
fi

if ! skip dynamics; then
  stamp "6. dynamics against Pinocchio"
  step_begin dynamics
  VENV="$(dirname "$(dirname "$PYTHON")")" BUILD_DIR="$BUILD_DIR" JOBS=2 bash "$ROOT/bench/run_dynamics_bench.sh" | tee "$OUT/dynamics.txt"
  step_end dynamics
fi

if ! skip accuracy; then
  stamp "7. accuracy benchmark, reduced (--quick --sections paper random --jobs 1), now and as at the issue's start"
  step_begin accuracy
  "$PYTHON" "$ROOT/bench/accuracy.py" --count >"$OUT/accuracy_full_counts.json"
  "$PYTHON" "$ROOT/bench/accuracy.py" --count --quick --sections paper random >"$OUT/accuracy_quick_counts.json"
  for who in python fast; do
    rm -rf "$OUT/accuracy_$who"
    flag=()
    [[ $who == python ]] && flag=(--python-plant --reference-paths)
    "$PYTHON" "$ROOT/bench/accuracy.py" --quick --sections paper random --jobs 1 "${flag[@]}" \
      --out "$OUT/accuracy_$who" >"$OUT/accuracy_$who.txt"
    cp "$OUT/accuracy_$who/accuracy.json" "$OUT/accuracy_$who.json"
    rm -rf "$OUT/accuracy_$who/sim"
  done
  step_end accuracy
fi

stamp "summary"
echo "total $(($(date +%s) - T0))" >>"$OUT/steps.txt"
"$PYTHON" "$ROOT/bench/run_all_summary.py" "$OUT" \
  --daemon-seconds "$DAEMON_SECONDS" --e2e-seconds "$E2E_SECONDS" | tee "$OUT/summary.txt"
