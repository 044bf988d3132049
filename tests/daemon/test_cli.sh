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

for sig in TERM INT HUP; do
  timeout --preserve-status -s $sig 1 "$contactd" --config "$cfg" --lcm-url memq:// --realtime try --cpu 4000 \
    >/dev/null 2>"$work/err"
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
( timeout --preserve-status -s INT 1 "$contactd" --config "$cfg" --lcm-url memq:// 2>&1 >/dev/null
  echo $? >"$work/pipe_rc" ) | true
sleep 1.5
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
