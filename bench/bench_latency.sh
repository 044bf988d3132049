#!/bin/sh
# End-to-end latency of a live contactd over udpm beside its baseline, a bare
# LCM echo (bench/lcm_echo.cpp: decode JOINT_STATE, publish an answer of the
# particle-filter estimate's size at once), measured in the same private
# network namespace (multicast on loopback; nothing leaves it) and the same
# minutes, in alternating blocks: contactd, echo, contactd, echo, ...
# In every block bench_daemon_latency publishes JOINT_STATE at 1 kHz (the
# synthetic link-6 scenario: the filter runs from 10 % of the block on) and
# times each sample until its answer arrives; lost messages are counted.
# Only one responder runs at a time (each is started for its block and
# stopped after it), so neither loads the machine while the other is timed.
# The machine's steal time (/proc/stat) is recorded over every block.
# bench/latency_summary.py prints both distributions, their ratio at p50,
# p99, p99.9 and max, the steal, and the issue's targets; and contactd's
# detection (CONTACT_RESIDUAL), which goes out before pseudoinversion and the
# filter, with both latencies of the sample that starts the filter.
#
# Usage: bench/bench_latency.sh [SECONDS] [contactd options, e.g. --realtime try --priority 80 --cpu 1]
#   SECONDS: total per responder (default 60), in BLOCKS blocks each (default 6).
# Environment: BUILD_DIR (default <repo>/build); BLOCKS; OUT (directory for the
# per-block raw files and latency.json, default a temporary one, removed);
# TOOL_PRIORITY=N runs publisher/subscriber and the echo under SCHED_FIFO N
# (chrt), so that on a loaded machine their own wake-ups do not dominate.
# RESPONDER_CPU and TOOL_CPU (defaults 0 and 1 where there are two CPUs or
# more, "" for none): the responder, contactd or the echo alike, runs on one
# CPU (taskset), as a deployed contactd would (--cpu), and the publisher and
# subscriber on the other, as a controller would.  Unpinned on this 2-CPU
# machine (and with the responder alone pinned), the subscriber was sometimes
# woken on the CPU contactd was busy on (the filter's 0.4 ms start) and
# queued behind it: the onset's detection then arrived with the estimate
# (3 blocks of 6, and 2 of 6).
# PYTHON: the interpreter for the summary (default <repo>/.venv/bin/python, else python3).
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
if [ "${CONTACTD_IN_NETNS:-}" != 1 ]; then
  exec env CONTACTD_IN_NETNS=1 unshare -n sh "$0" "$@"
fi
seconds=${1:-60}
[ $# -gt 0 ] && shift
blocks=${BLOCKS:-6}
python=${PYTHON:-$root/.venv/bin/python}
[ -x "$python" ] || python=python3
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
# 4 MB socket buffers (the kernel default, ~200 KB, overflows when a loaded
# machine starves a reader for a few tens of ms: every process in the group
# receives every channel).
url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
keep=1
out=${OUT:-}
if [ -z "$out" ]; then
  out=$(mktemp -d)
  keep=0
fi
mkdir -p "$out"
block_s=$(awk -v s="$seconds" -v b="$blocks" 'BEGIN { printf "%.3f", s / b }')
prefix=""
[ -n "${TOOL_PRIORITY:-}" ] && prefix="chrt -f $TOOL_PRIORITY"
two=0
[ "$(nproc)" -ge 2 ] && two=1
if [ -z "${RESPONDER_CPU+set}" ]; then
  RESPONDER_CPU=""
  [ $two = 1 ] && RESPONDER_CPU=0
fi
if [ -z "${TOOL_CPU+set}" ]; then
  TOOL_CPU=""
  [ $two = 1 ] && TOOL_CPU=1
fi
pin=""
[ -n "$RESPONDER_CPU" ] && pin="taskset -c $RESPONDER_CPU"
toolpin=""
[ -n "$TOOL_CPU" ] && toolpin="taskset -c $TOOL_CPU"

cpu_line() { head -n 1 /proc/stat; }

# contactd's options, split on blanks (no quoting inside an option).
contactd_args="$*"
b=0
while [ $b -lt "$blocks" ]; do
  for who in contactd echo; do
    log="$out/$who-$b.stderr"
    if [ $who = contactd ]; then
      # shellcheck disable=SC2086
      set -- $contactd_args
      $pin "$build/daemon/contactd" --config "$root/config/lwr4plus.yaml" --lcm-url "$url" "$@" 2>"$log" &
    else
      $pin $prefix "$build/bench/lcm_echo" --url "$url" 2>"$log" &
    fi
    pid=$!
    i=0
    until grep -q "live on" "$log" 2>/dev/null; do
      i=$((i + 1))
      if [ $i -gt 100 ]; then
        echo "$who did not start:" >&2
        cat "$log" >&2
        kill "$pid" 2>/dev/null || true
        exit 1
      fi
      sleep 0.1
    done
    cpu_line >"$out/$who-$b.stat0"
    # contactd's detection (CONTACT_RESIDUAL, published before the estimates)
    # is timed too; the echo publishes none.
    detection=""
    [ $who = contactd ] && detection="--detection-dump $out/$who-$b.det"
    # shellcheck disable=SC2086
    $toolpin $prefix "$build/bench/bench_daemon_latency" --url "$url" --seconds "$block_s" \
      --dump "$out/$who-$b.lat" $detection >"$out/$who-$b.stdout" 2>>"$out/$who-$b.tool"
    cpu_line >"$out/$who-$b.stat1"
    kill -INT "$pid"
    wait "$pid" || true
    printf 'block %d %-8s ' "$b" "$who" >&2
    grep "all samples" "$out/$who-$b.stdout" >&2 || cat "$out/$who-$b.stdout" >&2
  done
  b=$((b + 1))
done
"$python" "$root/bench/latency_summary.py" "$out" --blocks "$blocks" --seconds "$seconds"
[ $keep = 1 ] || rm -rf "$out"
