#!/bin/sh
# Bad configurations: `contactd --check-config` exits 2 with a message naming
# the file and the key or element, for an unknown key, a wrong type, an
# out-of-range value, a missing URDF and a URDF naming a missing mesh; the
# good config exits 0.  Usage: test_bad_config.sh CONTACTD SOURCE_DIR WORK_DIR
set -u
contactd=$1 src=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
good="$src/config/lwr4plus.yaml"
urdf="$src/config/lwr4plus/lwr4plus.urdf"
failures=0

# expect NAME EXPECTED_EXIT CONFIG WORD...: exit status and every word in the message
expect() {
  name=$1 code=$2 file=$3
  shift 3
  "$contactd" --config "$file" --check-config >"$work/$name.out" 2>"$work/$name.err"
  got=$?
  if [ "$got" -ne "$code" ]; then
    echo "FAIL $name: exit $got, expected $code"; cat "$work/$name.err"; failures=$((failures + 1)); return
  fi
  for w in "$@"; do
    if ! grep -qF -- "$w" "$work/$name.err"; then
      echo "FAIL $name: message lacks '$w':"; cat "$work/$name.err"; failures=$((failures + 1)); return
    fi
  done
  echo "ok   $name: exit $got: $(head -c 300 "$work/$name.err")"
}

# A copy of the good config in WORK, with the URDF path made absolute.
variant() {
  sed "s|urdf: lwr4plus/lwr4plus.urdf|urdf: $urdf|" "$good" >"$work/$1.yaml"
}

expect good 0 "$good"
grep -q "configuration OK" "$work/good.out" || { echo "FAIL good: no summary"; failures=$((failures + 1)); }

variant unknown_key
sed -i 's|^  max_gap: |  max_gapp: 0.05\n  max_gap: |' "$work/unknown_key.yaml"
expect unknown_key 2 "$work/unknown_key.yaml" "$work/unknown_key.yaml" "input.max_gapp" "unknown key"

variant wrong_type
sed -i 's|^  num_particles: .*|  num_particles: lots|' "$work/wrong_type.yaml"
expect wrong_type 2 "$work/wrong_type.yaml" "$work/wrong_type.yaml" "cpf.num_particles" "wrong type"

variant out_of_range
sed -i 's|^  limit_margin: .*|  limit_margin: -1.0|' "$work/out_of_range.yaml"
expect out_of_range 2 "$work/out_of_range.yaml" "$work/out_of_range.yaml" "input.limit_margin" "must be in"

variant missing_urdf
sed -i "s|urdf: $urdf|urdf: no_such_robot.urdf|" "$work/missing_urdf.yaml"
expect missing_urdf 2 "$work/missing_urdf.yaml" "$work/missing_urdf.yaml" "robot.urdf" "no_such_robot.urdf"

# A URDF next to the real meshes, one of which it misnames.
mkdir -p "$work/robot"
ln -s "$src/config/lwr4plus/meshes" "$work/robot/meshes"
sed 's|meshes/lwr_link_3.stl|meshes/lwr_link_3_missing.stl|' "$urdf" >"$work/robot/lwr4plus.urdf"
sed "s|urdf: lwr4plus/lwr4plus.urdf|urdf: robot/lwr4plus.urdf|" "$good" >"$work/missing_mesh.yaml"
expect missing_mesh 2 "$work/missing_mesh.yaml" "$work/missing_mesh.yaml" "lwr_link_3_missing.stl"


# Accepted by --check-config before, and then misbehaving (reliability review).
variant duplicate_key
sed -i 's|^  k_sigma: .*|  k_sigma: 5.0\n  k_sigma: 50.0|' "$work/duplicate_key.yaml"
expect duplicate_key 2 "$work/duplicate_key.yaml" "$work/duplicate_key.yaml" "detector.k_sigma" "duplicate key"

# The release level must lie below the threshold (issue 8's release rule).
variant release_sigma
sed -i 's|^  release_sigma: .*|  release_sigma: 6.0|' "$work/release_sigma.yaml"
expect release_sigma 2 "$work/release_sigma.yaml" "$work/release_sigma.yaml" "detector.release_sigma" "must be < detector.k_sigma"

variant gravity_scalar
sed -i 's|^  gravity: .*|  gravity: 5|' "$work/gravity_scalar.yaml"
expect gravity_scalar 2 "$work/gravity_scalar.yaml" "$work/gravity_scalar.yaml" "robot.gravity" "list of 3 numbers"
variant gravity_short
sed -i 's|^  gravity: .*|  gravity: [0, -9.81]|' "$work/gravity_short.yaml"
expect gravity_short 2 "$work/gravity_short.yaml" "robot.gravity" "needs 3 values (x, y, z"
if grep -q "one per joint" "$work/gravity_short.err"; then echo "FAIL gravity_short: says 'one per joint'"; failures=$((failures + 1)); fi

variant empty_channel
sed -i 's|^  joint_state: .*|  joint_state: ""|' "$work/empty_channel.yaml"
expect empty_channel 2 "$work/empty_channel.yaml" "$work/empty_channel.yaml" "channels.joint_state" "must not be empty"

variant output_on_input
sed -i 's|^  residual: .*|  residual: JOINT_STATE|' "$work/output_on_input.yaml"
expect output_on_input 2 "$work/output_on_input.yaml" "channels.residual" "is also channels.joint_state"

variant regex_channel
sed -i 's|^  joint_state: .*|  joint_state: ".*"|' "$work/regex_channel.yaml"
expect regex_channel 2 "$work/regex_channel.yaml" "channels.joint_state" "not a regular expression"

variant two_outputs
sed -i 's|^  cpf: .*|  cpf: CONTACT_PINV|' "$work/two_outputs.yaml"
expect two_outputs 2 "$work/two_outputs.yaml" "channels.cpf" "is also channels.pinv"

variant url_scheme
sed -i 's|^  url: .*|  url: "udpx://239.255.76.67:7667"|' "$work/url_scheme.yaml"
expect url_scheme 2 "$work/url_scheme.yaml" "$work/url_scheme.yaml" "lcm.url" "unknown LCM provider 'udpx'"

# A key file others can read is refused; an owner-only one is accepted.
printf '0123456789abcdef0123456789abcdef\n' >"$work/key"
chmod 644 "$work/key"
variant key_open
sed -i "s|^  auth_key_file: .*|  auth_key_file: $work/key|" "$work/key_open.yaml"
expect key_open 2 "$work/key_open.yaml" "input.auth_key_file" "readable by others" "chmod 600"
chmod 600 "$work/key"
expect key_private 0 "$work/key_open.yaml"
printf 'short\n' >"$work/short_key" && chmod 600 "$work/short_key"
sed "s|auth_key_file: .*|auth_key_file: $work/short_key|" "$work/key_open.yaml" >"$work/key_short.yaml"
expect key_short 2 "$work/key_short.yaml" "input.auth_key_file" "at least 16 bytes"

# Unreadable: as an unprivileged user (root reads everything).
variant unreadable
chmod 600 "$work/unreadable.yaml"
if command -v setpriv >/dev/null && [ "$(id -u)" -eq 0 ]; then
  chmod o+rx "$work"
  # The folders above may not be open to others: then the message must say
  # so too (it used to say "file not found").
  setpriv --reuid=nobody --regid=nogroup --clear-groups "$contactd" --config "$work/unreadable.yaml" --check-config \
    >"$work/unreadable.out" 2>"$work/unreadable.err"
  got=$?
  if [ "$got" -eq 2 ] && grep -qF "Permission denied" "$work/unreadable.err" && ! grep -q "not valid YAML" "$work/unreadable.err"; then
    echo "ok   unreadable: exit 2: $(cat "$work/unreadable.err")"
  else
    echo "FAIL unreadable: exit $got: $(cat "$work/unreadable.err")"; failures=$((failures + 1))
  fi
fi

# A garbage "STL": the message names the file and shows no raw bytes.
mkdir -p "$work/garbage"
ln -s "$src/config/lwr4plus/meshes" "$work/garbage/meshes_real"
mkdir -p "$work/garbage/meshes"
for f in "$src"/config/lwr4plus/meshes/*.stl; do ln -s "$f" "$work/garbage/meshes/$(basename "$f")"; done
rm "$work/garbage/meshes/lwr_link_4.stl"
{ printf 'solid \001\002\377\376'; head -c 300 /dev/urandom; } >"$work/garbage/meshes/lwr_link_4.stl"
cp "$urdf" "$work/garbage/lwr4plus.urdf"
sed "s|urdf: lwr4plus/lwr4plus.urdf|urdf: garbage/lwr4plus.urdf|" "$good" >"$work/garbage_stl.yaml"
expect garbage_stl 2 "$work/garbage_stl.yaml" "lwr_link_4.stl"
if LC_ALL=C grep -q '[^[:print:][:space:]]' "$work/garbage_stl.err"; then
  echo "FAIL garbage_stl: the message has raw bytes"; failures=$((failures + 1))
fi

expect no_such_config 2 "$work/nothing.yaml" "$work/nothing.yaml"

"$contactd" --bogus >/dev/null 2>&1
[ $? -eq 2 ] && echo "ok   bad usage: exit 2" || { echo "FAIL bad usage: exit not 2"; failures=$((failures + 1)); }
"$contactd" --help | grep -q "Exit status" && echo "ok   --help" || { echo "FAIL --help"; failures=$((failures + 1)); }
"$contactd" --version | grep -q "^contactd [0-9]" && echo "ok   --version" || { echo "FAIL --version"; failures=$((failures + 1)); }

[ "$failures" -eq 0 ] || { echo "$failures failure(s)"; exit 1; }
