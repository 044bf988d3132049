#!/bin/sh
# Live contactd over udpm inside a private network namespace (nothing leaves
# it): play a recorded log with bad messages mixed in through lcm-logplayer,
# record everything (lcmlog_tool record), stop contactd with SIGINT, and check the
# recording: one estimate per accepted sample, a last "stopping" status whose
# counters match what the pipeline makes of the sent log.  Every step has a
# timeout.  Usage: test_udpm.sh CONTACTD LCMLOG_TOOL SOURCE_DIR WORK_DIR
set -eu
contactd=$1 tool=$2 src=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
if [ "${CONTACTD_IN_NETNS:-}" != 1 ]; then
  if ! unshare -n true 2>/dev/null; then
    echo "SKIP: unshare -n is not permitted here"
    exit 77
  fi
  exec env CONTACTD_IN_NETNS=1 unshare -n sh "$0" "$@"
fi
ip link set lo up
ip link set lo multicast on
ip route add 224.0.0.0/4 dev lo
# 4 MB socket buffers (the kernel default, ~200 KB, overflows when a loaded
# machine starves a reader for a few tens of ms: every process in the group
# receives every channel).
url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
cfg="$src/config/lwr4plus.yaml"
"$tool" make-bad "$src/tests/data/golden_in.lcmlog" "$work/sent.lcmlog"

# The recording: lcmlog_tool record rather than lcm-logger, whose default
# 30-message queue drops bursts on a loaded machine.
"$tool" record "$url" "$work/received.lcmlog" 60 >"$work/logger.out" 2>&1 &
logger=$!
timeout -s INT 60 "$contactd" --config "$cfg" --lcm-url "$url" >"$work/contactd.out" 2>"$work/contactd.err" &
daemon=$!
# Wait until contactd is up (it says so on stderr) and the logger is running.
i=0
until grep -q "live on" "$work/contactd.err" 2>/dev/null && grep -q recording "$work/logger.out" 2>/dev/null; do
  i=$((i + 1))
  if [ $i -gt 300 ]; then echo "FAIL: contactd did not start"; cat "$work/contactd.err"; exit 1; fi
  sleep 0.1
done
# Generous settling times: CI machines are shared and loaded.
sleep 2
timeout 60 /usr/bin/lcm-logplayer -s 1 -l "$url" "$work/sent.lcmlog" >"$work/player.out" 2>&1
sleep 2
kill -INT $daemon
rc=0
wait $daemon || rc=$?
sleep 0.3
kill -INT $logger 2>/dev/null || true
wait $logger 2>/dev/null || true
cat "$work/contactd.err"
if [ $rc -ne 0 ]; then echo "FAIL: contactd exited with $rc"; exit 1; fi
"$tool" check-live "$cfg" "$work/sent.lcmlog" "$work/received.lcmlog"
