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

expect no_such_config 2 "$work/nothing.yaml" "$work/nothing.yaml"

"$contactd" --bogus >/dev/null 2>&1
[ $? -eq 2 ] && echo "ok   bad usage: exit 2" || { echo "FAIL bad usage: exit not 2"; failures=$((failures + 1)); }
"$contactd" --help | grep -q "Exit status" && echo "ok   --help" || { echo "FAIL --help"; failures=$((failures + 1)); }
"$contactd" --version | grep -q "^contactd [0-9]" && echo "ok   --version" || { echo "FAIL --version"; failures=$((failures + 1)); }

[ "$failures" -eq 0 ] || { echo "$failures failure(s)"; exit 1; }
