#!/bin/sh
# Drift check of the parameter table (daemon/src/parameters.cpp): the
# checked-in config/lwr4plus.yaml must equal `contactd --print-parameters
# --format yaml`, and README.md's lines between its parameters:begin and
# parameters:end markers must equal `--format markdown` (key, default,
# range, unit and meaning of every key, and the file's own values).
# Usage: test_parameters.sh CONTACTD SOURCE_DIR WORK_DIR [--update]
# (--update rewrites both from the table instead of failing).
set -u
contactd=$1 src=$2 work=$3 update=${4:-}
rm -rf "$work" && mkdir -p "$work"
yaml="$src/config/lwr4plus.yaml"
readme="$src/README.md"
failures=0

"$contactd" --print-parameters --format yaml >"$work/lwr4plus.yaml" || { echo "FAIL --print-parameters --format yaml"; exit 1; }
"$contactd" --print-parameters --format markdown >"$work/table.md" || { echo "FAIL --print-parameters --format markdown"; exit 1; }
"$contactd" --print-parameters --format json >/dev/null 2>&1
[ $? -eq 2 ] || { echo "FAIL --format json: exit not 2"; failures=$((failures + 1)); }

begins=$(grep -c '^<!-- parameters:begin' "$readme")
ends=$(grep -c '^<!-- parameters:end' "$readme")
if [ "$begins" -ne 1 ] || [ "$ends" -ne 1 ]; then
  echo "FAIL README.md: needs one '<!-- parameters:begin' and one '<!-- parameters:end' line, has $begins and $ends"
  exit 1
fi
awk '/^<!-- parameters:end/ { inside = 0 } inside { print } /^<!-- parameters:begin/ { inside = 1 }' "$readme" \
  >"$work/readme_table.md"

if [ "$update" = "--update" ]; then
  cp "$work/lwr4plus.yaml" "$yaml"
  awk -v table="$work/table.md" '
    /^<!-- parameters:end/ { inside = 0 }
    !inside { print }
    /^<!-- parameters:begin/ { inside = 1; while ((getline line < table) > 0) print line }' "$readme" >"$work/README.md"
  cp "$work/README.md" "$readme"
  echo "updated $yaml and $readme from the table"
  exit 0
fi

if diff -u "$yaml" "$work/lwr4plus.yaml" >"$work/yaml.diff"; then
  echo "ok   config/lwr4plus.yaml is the table's"
else
  echo "FAIL config/lwr4plus.yaml has drifted from daemon/src/parameters.cpp (- file, + table):"
  cat "$work/yaml.diff"
  failures=$((failures + 1))
fi
if diff -u "$work/readme_table.md" "$work/table.md" >"$work/readme.diff"; then
  echo "ok   README.md's configuration table is the table's"
else
  echo "FAIL README.md's configuration table has drifted from daemon/src/parameters.cpp (- README, + table):"
  cat "$work/readme.diff"
  failures=$((failures + 1))
fi

# The file the table writes is a valid configuration.
"$contactd" --config "$yaml" --check-config >"$work/check.out" 2>&1 || { echo "FAIL --check-config:"; cat "$work/check.out"; failures=$((failures + 1)); }
n_table=$(grep -c '^| `' "$work/table.md")
n_values=$(grep -c '^  [a-z_]*\.[a-z_.]* = ' "$work/check.out")
[ "$n_table" -eq "$n_values" ] && echo "ok   --check-config prints all $n_values parameters" ||
  { echo "FAIL --check-config prints $n_values parameters, the table has $n_table"; failures=$((failures + 1)); }

if [ "$failures" -ne 0 ]; then
  echo "$failures failure(s). If the table is right: sh tests/daemon/test_parameters.sh build/daemon/contactd . /tmp/params --update"
  exit 1
fi
