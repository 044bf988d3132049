#!/bin/sh
# contactd's command line: real-time settings under "enforce" and "try",
# SIGTERM and SIGINT stop it cleanly (exit 0, a last status), runtime failures
# exit 1.  Live runs use memq:// (in-process: nothing is sent anywhere).
# Usage: test_cli.sh CONTACTD SOURCE_DIR WORK_DIR
set -u
contactd=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
cfg="$src/config/lwr4plus.yaml"
failures=0
fail() { echo "FAIL $1"; cat "$work/err" 2>/dev/null; failures=$((failures + 1)); }

"$contactd" --config "$cfg" --lcm-url memq:// --realtime enforce --cpu 4000 >/dev/null 2>"$work/err"
rc=$?
if [ $rc -eq 1 ] && grep -q "realtime.cpu" "$work/err"; then echo "ok   enforce refused: exit 1: $(cat "$work/err" | tr '\n' ' ')"; else fail "enforce refused: exit $rc"; fi

# live_then SIG ARGS...: start live contactd, send SIG once it says it is
# live (start-up takes seconds in a sanitizer build), give its exit status.
live_then() {
  sig=$1
  shift
  rm -f "$work/err"  # else the last run's "live on" may be read before this one's redirect empties it
  "$contactd" --config "$cfg" --lcm-url memq:// "$@" >/dev/null 2>"$work/err" &
  pid=$!
  i=0
  while ! grep -q "live on" "$work/err" 2>/dev/null && [ $i -lt 600 ] && kill -0 $pid 2>/dev/null; do
    sleep 0.1
    i=$((i + 1))
  done
  kill -s "$sig" $pid 2>/dev/null
  wait $pid
}

for sig in TERM INT HUP; do
  live_then $sig --realtime try --cpu 4000
  rc=$?
  if [ $rc -eq 0 ] && grep -q "warning: real-time settings not applied" "$work/err" && grep -q "stopped:" "$work/err"; then
    echo "ok   try warns and runs; SIG$sig stops it: exit 0"
  else
    fail "try + SIG$sig: exit $rc"
  fi
done

"$contactd" --config "$cfg" --lcm-url "nosuchprovider://" >/dev/null 2>"$work/err"
rc=$?
[ $rc -eq 2 ] && grep -q "unknown LCM provider 'nosuchprovider'" "$work/err" && echo "ok   unknown LCM provider: exit 2" ||
  fail "unknown LCM provider: exit $rc"
"$contactd" --config "$cfg" --lcm-url "udpm://300.1.2.3:7667" >/dev/null 2>"$work/err"
rc=$?
[ $rc -eq 1 ] && echo "ok   unusable LCM URL: exit 1" || fail "unusable LCM URL: exit $rc"

# stderr into a closed pipe (a log reader that went away): SIGPIPE must not
# kill the live daemon (it used to end with 141 at its first line).
# Its stderr cannot be watched, so wait three times its start-up (timed with
# --check-config; seconds in a sanitizer build) before SIGINT.
t0=$(date +%s%N)
"$contactd" --config "$cfg" --check-config >/dev/null 2>&1
settle_ms=$(( ($(date +%s%N) - t0) / 1000000 * 3 + 500 ))
rm -f "$work/pipe_rc" "$work/pipe_pid"
( "$contactd" --config "$cfg" --lcm-url memq:// 2>&1 >/dev/null &
  echo $! >"$work/pipe_pid"
  wait $!
  echo $? >"$work/pipe_rc" ) | true &
sleep "$(awk "BEGIN { print $settle_ms / 1000 }")"
kill -INT "$(cat "$work/pipe_pid")" 2>/dev/null
i=0
while [ ! -s "$work/pipe_rc" ] && [ $i -lt 300 ]; do sleep 0.1; i=$((i + 1)); done
rc=$(cat "$work/pipe_rc" 2>/dev/null || echo none)
[ "$rc" = 0 ] && echo "ok   live, stderr into a closed pipe: exit 0" || fail "live, stderr into a closed pipe: exit $rc"

"$contactd" --config "$cfg" --replay /nonexistent.lcmlog --output "$work/o.lcmlog" >/dev/null 2>"$work/err"
rc=$?
[ $rc -eq 1 ] && echo "ok   missing replay input: exit 1" || fail "missing replay input: exit $rc"

for args in "--replay x.lcmlog" "--output y.lcmlog" "--priority 150" "--realtime sometimes" "--cpu" ""; do
  # shellcheck disable=SC2086
  "$contactd" --config "$cfg" $args --check-config >/dev/null 2>"$work/err"
  rc=$?
  if [ -z "$args" ]; then
    [ $rc -eq 0 ] && echo "ok   --check-config: exit 0" || fail "--check-config: exit $rc"
  else
    [ $rc -eq 2 ] && echo "ok   bad usage '$args': exit 2" || fail "bad usage '$args': exit $rc"
  fi
done

[ "$failures" -eq 0 ] || { echo "$failures failure(s)"; exit 1; }
