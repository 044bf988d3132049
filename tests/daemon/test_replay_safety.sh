#!/bin/sh
# contactd --replay's file safety: the input is never destroyed (same file,
# symlink, hard link), an existing output needs --force, only regular files
# are read (a directory, /dev/zero), damaged logs are reported with byte
# offsets and resynchronised (exit 1, or 0 with --allow-damaged), SIGINT,
# SIGTERM and SIGHUP stop it on a whole event with a last status (exit 1),
# SIGPIPE does not kill it, and a full disk leaves whole events (exit 1).
# Usage: test_replay_safety.sh CONTACTD LCMLOG_TOOL SOURCE_DIR WORK_DIR
# Exit 77 (skip) only if everything else passed and `unshare -m` (for the
# disk-full case) is not permitted.
set -u
contactd=$1 tool=$2 src=$3 work=$4
rm -rf "$work" && mkdir -p "$work"
cfg="$src/config/lwr4plus.yaml"
golden="$src/tests/data/golden_in.lcmlog"
failures=0
skipped=0
ok() { echo "ok   $1"; }
fail() { echo "FAIL $1"; sed 's/^/     | /' "$work/err" 2>/dev/null; failures=$((failures + 1)); }
replay() { "$contactd" --config "$cfg" --quiet "$@" >/dev/null 2>"$work/err"; }
# Fields of `lcmlog_tool events`'s total line: EVENTS DAMAGES DAMAGED_BYTES LAST_CHANNEL END_OFFSET.
total() { "$tool" events "$1" 2>/dev/null | tail -n 1; }
count() { "$tool" events "$1" "$2" 2>/dev/null; }
size() { wc -c <"$1" | tr -d ' '; }
# OFFSET SIZE CHANNEL of event number $2 (from 0) of log $1.
event_at() { "$tool" events "$1" | awk -v k="$2" '$1 == "event" { if (n++ == k) { print $2, $3, $6; exit } }'; }

in="$work/in.lcmlog"
cp "$golden" "$in"
js_all=$(count "$golden" JOINT_STATE)

# --- the input is never the output ------------------------------------------
ln -s in.lcmlog "$work/symlink.lcmlog"
ln "$in" "$work/hardlink.lcmlog"
for out in "$in" "$work/symlink.lcmlog" "$work/hardlink.lcmlog" "$work/./in.lcmlog"; do
  replay --replay "$in" --output "$out"
  rc=$?
  if [ $rc -eq 2 ] && grep -q "same file" "$work/err" && cmp -s "$in" "$golden" && [ ! -e "$out.partial" ]; then
    ok "--output $(basename "$out") is the input: exit 2, input untouched"
  else
    fail "--output $(basename "$out") is the input: exit $rc"
  fi
done

# --- an existing output needs --force ----------------------------------------
echo keep >"$work/exists.lcmlog"
replay --replay "$in" --output "$work/exists.lcmlog"
rc=$?
if [ $rc -eq 2 ] && grep -q -- "--force" "$work/err" && [ "$(cat "$work/exists.lcmlog")" = keep ]; then
  ok "existing output without --force: exit 2, left alone"
else
  fail "existing output without --force: exit $rc"
fi
replay --replay "$in" --output "$work/exists.lcmlog" --force
rc=$?
t=$(total "$work/exists.lcmlog")
if [ $rc -eq 0 ] && [ "$(echo "$t" | cut -d' ' -f3)" = 0 ] && [ "$(echo "$t" | cut -d' ' -f6)" = "$(size "$work/exists.lcmlog")" ]; then
  ok "existing output with --force: replaced (exit 0, $t)"
else
  fail "existing output with --force: exit $rc ($t)"
fi
replay --replay "$in" --output /dev/null
rc=$?
[ $rc -eq 2 ] && [ -c /dev/null ] && ok "--output /dev/null (not a regular file): exit 2" || fail "--output /dev/null: exit $rc"

# --- only regular files are read ---------------------------------------------
mkdir -p "$work/dir"
replay --replay "$work/dir" --output "$work/o_dir.lcmlog"
rc=$?
if [ $rc -eq 2 ] && grep -q "directory" "$work/err" && [ ! -e "$work/o_dir.lcmlog" ]; then ok "--replay DIR: exit 2"; else fail "--replay DIR: exit $rc"; fi
timeout 20 "$contactd" --config "$cfg" --quiet --replay /dev/zero --output "$work/o_zero.lcmlog" >/dev/null 2>"$work/err"
rc=$?
if [ $rc -eq 2 ] && grep -q "character device" "$work/err"; then ok "--replay /dev/zero: exit 2"; else fail "--replay /dev/zero: exit $rc (124: hung)"; fi

# --- damaged logs --------------------------------------------------------------
# Cut in the middle of event 2000.
set -- $(event_at "$golden" 2000)
off=$1 len=$2
head -c $((off + len / 2)) "$golden" >"$work/cut.lcmlog"
replay --replay "$work/cut.lcmlog" --output "$work/o_cut.lcmlog"
rc=$?
if [ $rc -eq 1 ] && grep -q "damaged at byte $off: $((len / 2)) bytes skipped" "$work/err"; then
  ok "log cut mid-event: exit 1, damage at byte $off reported"
else
  fail "log cut mid-event at byte $off: exit $rc"
fi

# 3000 bytes of garbage between events 1000 and 1001.
set -- $(event_at "$golden" 1001)
off=$1
{ head -c "$off" "$golden"; head -c 3000 /dev/urandom | tr '\355' 'x'; tail -c +$((off + 1)) "$golden"; } >"$work/garbage.lcmlog"
js_before=$(head -c "$off" "$golden" >"$work/head.lcmlog"; count "$work/head.lcmlog" JOINT_STATE)
replay --replay "$work/garbage.lcmlog" --output "$work/o_garbage.lcmlog"
rc=$?
if [ $rc -eq 1 ] && grep -q "damaged at byte $off: 3000 bytes skipped" "$work/err"; then
  ok "garbage mid-file: exit 1, damage at byte $off (3000 bytes) reported"
else
  fail "garbage mid-file at byte $off: exit $rc"
fi
replay --replay "$work/garbage.lcmlog" --output "$work/o_garbage2.lcmlog" --allow-damaged
rc=$?
js=$(count "$work/o_garbage2.lcmlog" JOINT_STATE)
if [ $rc -eq 0 ] && grep -q "warning:" "$work/err" && [ "$js" = "$js_all" ]; then
  ok "garbage mid-file, --allow-damaged: exit 0, all $js joint states replayed ($js_before before the damage)"
else
  fail "garbage mid-file, --allow-damaged: exit $rc, $js of $js_all joint states"
fi

# One bad event header: event 1500's channel length set to -1.
set -- $(event_at "$golden" 1500)
off=$1 len=$2 chan=$3
cp "$golden" "$work/badheader.lcmlog"
printf '\377\377\377\377' | dd of="$work/badheader.lcmlog" bs=1 seek=$((off + 20)) conv=notrunc 2>/dev/null
replay --replay "$work/badheader.lcmlog" --output "$work/o_badheader.lcmlog" --allow-damaged
rc=$?
js=$(count "$work/o_badheader.lcmlog" JOINT_STATE)
want=$js_all
[ "$chan" = JOINT_STATE ] && want=$((js_all - 1))
if [ $rc -eq 0 ] && grep -q "damaged at byte $off: $len bytes skipped (bad channel length -1" "$work/err" && [ "$js" = "$want" ]; then
  ok "one bad event header: the event ($len bytes at $off) skipped, $js joint states replayed"
else
  fail "one bad event header at byte $off: exit $rc, $js joint states (want $want)"
fi

# --- signals stop it on a whole event, with a last status ------------------------
long="$work/long.lcmlog"
i=0
while [ $i -lt 60 ]; do cat "$golden"; i=$((i + 1)); done >"$long"
for sig in INT TERM HUP; do
  out="$work/o_sig.lcmlog"
  rm -f "$out" "$out.partial"
  "$contactd" --config "$cfg" --replay "$long" --output "$out" >/dev/null 2>"$work/err" &
  pid=$!
  # Signal once it is replaying (the output has events): start-up takes
  # seconds in a sanitizer build.
  i=0
  while [ ! -s "$out.partial" ] && [ $i -lt 600 ] && kill -0 $pid 2>/dev/null; do sleep 0.1; i=$((i + 1)); done
  sleep 0.2
  kill -s $sig $pid
  wait $pid
  rc=$?
  t=$(total "$out")
  set -- $t
  if [ $rc -eq 1 ] && grep -q "interrupted" "$work/err" && [ "$3" = 0 ] && [ "$5" = CONTACT_STATUS ] &&
     [ "$6" = "$(size "$out")" ] && [ ! -e "$out.partial" ] && [ "$2" -gt 0 ]; then
    ok "SIG$sig mid-replay: exit 1, $2 whole events, the last one on CONTACT_STATUS"
  else
    fail "SIG$sig mid-replay: exit $rc, output: $t, $(size "$out" 2>/dev/null) bytes"
  fi
done
rm -f "$long" "$work/o_sig.lcmlog"

# --- SIGPIPE: stderr into a closed pipe ------------------------------------------
rm -f "$work/o_pipe.lcmlog"
{ "$contactd" --config "$cfg" --replay "$in" --output "$work/o_pipe.lcmlog" 2>&1; echo $? >"$work/rc_pipe"; } | true
rc=$(cat "$work/rc_pipe")
t=$(total "$work/o_pipe.lcmlog")
if [ "$rc" = 0 ] && [ "$(echo "$t" | cut -d' ' -f5)" = CONTACT_STATUS ]; then
  ok "stderr into a closed pipe: exit 0 (SIGPIPE ignored), output complete"
else
  echo >"$work/err"
  fail "stderr into a closed pipe: exit $rc (141: killed by SIGPIPE)"
fi

# --- disk full -------------------------------------------------------------------
mkdir -p "$work/full"
if unshare -m true 2>/dev/null; then
  unshare -m sh -c '
    mount -t tmpfs -o size=256k tmpfs "$1" || exit 99
    "$2" --config "$3" --quiet --replay "$4" --output "$1/out.lcmlog" >/dev/null 2>"$5/err"
    echo $? >"$5/rc_full"
    "$6" events "$1/out.lcmlog" | tail -n 1 >"$5/total_full"
    wc -c <"$1/out.lcmlog" | tr -d " " >"$5/size_full"
    ls "$1" >"$5/ls_full"' sh "$work/full" "$contactd" "$cfg" "$in" "$work" "$tool"
  rc=$(cat "$work/rc_full" 2>/dev/null)
  set -- $(cat "$work/total_full" 2>/dev/null)
  if [ "$rc" = 1 ] && grep -q "out.lcmlog.partial: write failed: No space left on device" "$work/err" &&
     [ "${3:-x}" = 0 ] && [ "${6:-x}" = "$(cat "$work/size_full")" ] && [ "$(cat "$work/ls_full")" = out.lcmlog ]; then
    ok "disk full: exit 1, file and reason named, output truncated to $2 whole events ($6 bytes)"
  else
    fail "disk full: exit $rc, output: $*, files: $(cat "$work/ls_full" 2>/dev/null)"
  fi
else
  echo "skip disk full: unshare -m not permitted"
  skipped=1
fi

[ "$failures" -eq 0 ] || { echo "$failures failure(s)"; exit 1; }
[ "$skipped" -eq 0 ] || exit 77
echo "all replay safety checks passed"
