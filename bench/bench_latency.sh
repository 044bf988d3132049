#!/bin/sh
# End-to-end latency of a live contactd over udpm, inside a private network
# namespace (multicast on loopback; nothing leaves the namespace):
# bench_daemon_latency publishes JOINT_STATE at 1 kHz for SECONDS and times
# each sample until its CONTACT_CPF answer arrives; lost messages counted.
# Usage: bench/bench_latency.sh [SECONDS] [contactd options, e.g. --realtime try --priority 80 --cpu 1]
# Environment: BUILD_DIR (default <repo>/build); TOOL_PRIORITY=N runs the
# publisher/subscriber under SCHED_FIFO N too (chrt), so that on a loaded
# machine its own wake-ups do not dominate the figures.
set -eu
root=$(cd "$(dirname "$0")/.." && pwd)
build=${BUILD_DIR:-$root/build}
if [ "${CONTACTD_IN_NETNS:-}" != 1 ]; then
  exec env CONTACTD_IN_NETNS=1 unshare -n sh "$0" "$@"
fi
seconds=${1:-60}
[ $# -gt 0 ] && shift
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
# 4 MB socket buffers (the kernel default, ~200 KB, overflows when a loaded
# machine starves a reader for a few tens of ms: every process in the group
# receives every channel).
url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
err=$(mktemp)
"$build/daemon/contactd" --config "$root/config/lwr4plus.yaml" --lcm-url "$url" "$@" 2>"$err" &
daemon=$!
i=0
until grep -q "live on" "$err"; do
  i=$((i + 1))
  [ $i -gt 100 ] && { echo "contactd did not start:"; cat "$err"; kill $daemon; exit 1; }
  sleep 0.1
done
prefix=""
[ -n "${TOOL_PRIORITY:-}" ] && prefix="chrt -f $TOOL_PRIORITY"
$prefix "$build/bench/bench_daemon_latency" --url "$url" --seconds "$seconds"
kill -INT $daemon
wait $daemon || true
cat "$err"
rm -f "$err"
