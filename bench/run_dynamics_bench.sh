#!/usr/bin/env bash
# Our dynamics against Pinocchio's, same states, same loop, same run.
#
# Builds bench_dynamics_loop (main build) and bench/pinocchio (a separate
# CMake project against the C++ library in the pin wheel of $VENV, into
# $BUILD_DIR/bench-pinocchio), writes one seeded states file, runs the
# executables interleaved (ours, Pinocchio, Pinocchio inline; $ROUNDS rounds)
# pinned to one core, and prints per quantity the median and p90 ns per call
# (pooled over the batches of all rounds) and the ratio ours / Pinocchio.
#
# usage: bench/run_dynamics_bench.sh [--help]
# environment (defaults in brackets):
#   VENV       venv with pin installed [<repo>/.venv, else /tmp/probe-venv]
#   BUILD_DIR  configured main build tree [<repo>/build]
#   ROUNDS     interleaved rounds [5]
#   BATCHES    batches per quantity and round, one pass over the states each [20]
#   N_STATES   random states [1000]
#   SEED       seed of the states [20261213]
#   CPU        core to pin to with taskset [1]; empty: no pinning
#   JOBS       parallel compile jobs [1]
#   OUT        where the states and raw results go [<BUILD_DIR>/bench-pinocchio/results]
set -euo pipefail

if [[ "${1:-}" == "-h" || "${1:-}" == "--help" ]]; then
  sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'
  exit 0
fi
if [[ $# -gt 0 ]]; then
  echo "$0: no arguments expected (try --help)" >&2
  exit 2
fi

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD_DIR="${BUILD_DIR:-$ROOT/build}"
ROUNDS="${ROUNDS:-5}"
BATCHES="${BATCHES:-20}"
N_STATES="${N_STATES:-1000}"
SEED="${SEED:-20261213}"
CPU="${CPU-1}"
JOBS="${JOBS:-1}"
URDF="$ROOT/config/lwr4plus/lwr4plus.urdf"
PIN_BUILD="$BUILD_DIR/bench-pinocchio"
OUT="${OUT:-$PIN_BUILD/results}"

if [[ -z "${VENV:-}" ]]; then
  VENV="$ROOT/.venv"
  [[ -x "$VENV/bin/python" ]] || VENV=/tmp/probe-venv
fi
PY="$VENV/bin/python"
[[ -x "$PY" ]] || { echo "$0: no python in VENV=$VENV" >&2; exit 1; }

# The wheel's prefix (site-packages/cmeel.prefix), the one holding pinocchio.
PREFIX="$("$PY" - <<'EOF'
import os, sys
import cmeel
for p in cmeel.__path__:
    prefix = os.path.join(os.path.dirname(p), "cmeel.prefix")
    if os.path.isdir(os.path.join(prefix, "include", "pinocchio")):
        print(prefix)
        sys.exit(0)
sys.exit("no cmeel.prefix with include/pinocchio next to %s: is pin installed?" % list(cmeel.__path__))
EOF
)"
PIN_VERSION="$("$PY" -c 'import pinocchio; print(pinocchio.__version__)')"

echo "== building (main tree $BUILD_DIR; Pinocchio $PIN_VERSION from $PREFIX)"
[[ -f "$BUILD_DIR/CMakeCache.txt" ]] || { echo "$0: $BUILD_DIR is not a configured build tree" >&2; exit 1; }
cmake --build "$BUILD_DIR" --target bench_dynamics_loop -j"$JOBS"
GENERATOR=()
if [[ ! -f "$PIN_BUILD/CMakeCache.txt" ]] && command -v ninja >/dev/null; then GENERATOR=(-G Ninja); fi
cmake -S "$ROOT/bench/pinocchio" -B "$PIN_BUILD" "${GENERATOR[@]}" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$PREFIX" >/dev/null
cmake --build "$PIN_BUILD" -j"$JOBS"

OURS="$BUILD_DIR/bench/bench_dynamics_loop"
PIN="$PIN_BUILD/bench_pinocchio"
PIN_INLINE="$PIN_BUILD/bench_pinocchio_inline"
# The two sides must not share libraries: ours links Debian's urdfdom, the
# wheel's its own.
if ldd "$PIN" | grep -q -E 'x86_64-linux-gnu/lib(urdfdom|assimp|boost)'; then
  echo "$0: $PIN loads a system urdfdom/assimp/Boost:" >&2
  ldd "$PIN" | grep -E 'urdfdom|assimp|boost' >&2
  exit 1
fi

mkdir -p "$OUT"
STATES="$OUT/states.txt"
echo "== $N_STATES states (seed $SEED) -> $STATES"
"$PY" - "$URDF" "$STATES" "$N_STATES" "$SEED" <<'EOF'
import sys
import xml.etree.ElementTree as ET
import numpy as np

urdf, path, count, seed = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
robot = ET.parse(urdf).getroot()
joints = robot.findall("joint")
children = {j.find("child").get("link") for j in joints}
link = next(l.get("name") for l in robot.findall("link") if l.get("name") not in children)
lo, hi = [], []
while True:  # walk the chain from the root, as both loaders order the joints
    nxt = [j for j in joints if j.find("parent").get("link") == link]
    if not nxt:
        break
    j = nxt[0]
    if j.get("type") in ("revolute", "continuous"):
        lim = j.find("limit")
        if j.get("type") == "continuous" or lim is None:
            lo.append(-np.pi); hi.append(np.pi)
        else:
            lo.append(float(lim.get("lower"))); hi.append(float(lim.get("upper")))
    link = j.find("child").get("link")
rng = np.random.default_rng(seed)
n = len(lo)
qs = rng.uniform(lo, hi, size=(count, n))
vs = rng.uniform(-2.0, 2.0, size=(count, n))
with open(path, "w") as f:
    f.write("# q uniform within the limits of %s, qdot uniform in [-2, 2] rad/s, seed %d\n" % (urdf, seed))
    f.write("%d %d\n" % (count, n))
    for q, v in zip(qs, vs):
        f.write(" ".join("%.17g" % x for x in np.concatenate([q, v])) + "\n")
EOF

RUN=()
if [[ -n "$CPU" ]] && command -v taskset >/dev/null && [[ "$(nproc --all)" -gt "$CPU" ]]; then
  RUN=(taskset -c "$CPU")
fi
LOAD_BEFORE="$(cut -d' ' -f1-3 /proc/loadavg)"
echo "== $ROUNDS rounds x $BATCHES batches x $N_STATES calls, ${RUN[*]:-unpinned}, load average $LOAD_BEFORE"
ARGS=(--states "$STATES" --urdf "$URDF" --batches "$BATCHES")
for r in $(seq 1 "$ROUNDS"); do
  echo "   round $r/$ROUNDS: ours"
  "${RUN[@]}" "$OURS" "${ARGS[@]}" >"$OUT/ours.$r.tsv"
  echo "   round $r/$ROUNDS: Pinocchio (wheel's library)"
  "${RUN[@]}" "$PIN" "${ARGS[@]}" >"$OUT/pinocchio.$r.tsv"
  echo "   round $r/$ROUNDS: Pinocchio (instantiated from headers)"
  "${RUN[@]}" "$PIN_INLINE" "${ARGS[@]}" >"$OUT/pinocchio_inline.$r.tsv"
done
LOAD_AFTER="$(cut -d' ' -f1-3 /proc/loadavg)"

"$PY" - "$OUT" "$ROUNDS" "$LOAD_BEFORE" "$LOAD_AFTER" "$PIN_VERSION" <<'EOF'
import sys
import numpy as np

out, rounds, load_before, load_after, version = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
ORDER = ["fk", "M", "gravity", "beta", "residual", "jacobians", "Cqd", "CTqd"]
NAMES = {"fk": "FK", "M": "M", "gravity": "g", "beta": "beta", "residual": "M + beta",
         "jacobians": "7 link Jacobians", "Cqd": "C qd", "CTqd": "C^T qd"}


def load(name):
    """{(key, label): dict(wall=[...], cpu=[...], round_medians=[...], checksum=[...])}, in file order."""
    rows = {}
    for r in range(1, rounds + 1):
        with open("%s/%s.%d.tsv" % (out, name, r)) as f:
            for line in f:
                key, label, _, _, _, _, checksum, wall, cpu = line.rstrip("\n").split("\t")
                d = rows.setdefault((key, label), dict(wall=[], cpu=[], round_medians=[], checksum=[]))
                w = [float(x) for x in wall.split(",")]
                d["wall"] += w
                d["cpu"] += [float(x) for x in cpu.split(",")]
                d["round_medians"].append(np.median(w))
                d["checksum"].append(float(checksum))
    return rows


ours = load("ours")
ours_by_key = {k: v for (k, _), v in ours.items()}
ours_label = {k: l for (k, l) in ours}
bad = []


def table(name, title):
    theirs = load(name)
    print()
    print("ours vs Pinocchio %s: %s" % (version, title))
    print("ns per call: median and p90 over %d batches (%d rounds) of steady_clock time; ratio = ours / Pinocchio"
          % (len(next(iter(ours.values()))["wall"]), rounds))
    print("of the medians (round range: the lowest and highest ratio of one round's medians), cpu = the same")
    print("for the thread's CPU time; '=' rows give the same numbers as ours")
    print("(checksums compared), '~' rows do the equivalent work with another output")
    width = max(len(label) for (_, label) in theirs)
    fmt = "%-16s | %-" + str(width) + "s | %8s %8s | %8s %8s | %6s | %11s | %6s | %s"
    hdr = fmt % ("quantity", "Pinocchio call", "ours", "p90", "Pinoc.", "p90", "ratio", "round range", "cpu",
                 "check")
    print(hdr)
    print("-" * len(hdr))
    for key in ORDER:
        if key not in ours_by_key:
            continue
        o = ours_by_key[key]
        for (k, label), t in theirs.items():
            if k != key:
                continue
            om, op = np.median(o["wall"]), np.percentile(o["wall"], 90)
            tm, tp = np.median(t["wall"]), np.percentile(t["wall"], 90)
            rc = np.median(o["cpu"]) / np.median(t["cpu"])
            per_round = [a / b for a, b in zip(o["round_medians"], t["round_medians"])]
            spread_txt = "%.2f-%.2f" % (min(per_round), max(per_round))
            if label.startswith("="):
                a, b = o["checksum"][0], t["checksum"][0]
                ok = abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1.0)
                check = "ok" if ok else "MISMATCH %.17g vs %.17g" % (a, b)
                if not ok:
                    bad.append((name, key, label))
            else:
                check = "-"
            print(fmt % (NAMES[key], label, "%.0f" % om, "%.0f" % op, "%.0f" % tm, "%.0f" % tp,
                         "%.2f" % (om / tm), spread_txt, "%.2f" % rc, check))


print()
print("ours, per quantity (all include forward kinematics, as Pinocchio's algorithms do):")
for key in ORDER:
    if key in ours_by_key:
        print("  %-16s %s" % (NAMES[key], ours_label[key]))
table("pinocchio", "the wheel's compiled algorithms (libpinocchio_default)")
table("pinocchio_inline", "algorithms instantiated from the headers with our compiler and flags")
print()
spread = max(max(d["round_medians"]) / min(d["round_medians"]) for d in ours.values())
print("noise: load average %s before, %s after; the median of one round differs from another's by up"
      " to %.0f%% (ours)." % (load_before, load_after, 100 * (spread - 1)))
print("raw batches: %s/*.tsv" % out)
if bad:
    sys.exit("checksums differ from ours: %s" % bad)
EOF
