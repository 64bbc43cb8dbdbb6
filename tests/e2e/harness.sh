# The checks the end-to-end scripts share, sourced by them after they set gyrocal (the program)
# and moved into their work folder. Counts passed and failed; each script prints the totals.
#   check NAME COMMAND...                 the command must succeed
#   expect_fail NAME STATUS TEXT COMMAND... the command must exit STATUS with TEXT on stderr
#   check_json NAME FILE CONDITION        CONDITION, a python3 expression of d (FILE's JSON, parsed)
#                                         and of the modules json and math, must be true
#   json_value FILE EXPRESSION            prints the expression of d (FILE's JSON), for other checks
#   check_csv NAME FILE CONDITION         CONDITION, a python3 expression of rows (FILE's rows after
#                                         its header and comments, each a dict of floats by column)
#   need_pty NAME                         exits 77 (ctest's skip) when this machine opens no pseudo-
#                                         terminal (a chroot without /dev/pts), saying so
#   start_device ARGS...                  starts tests/support/serial_device.py ($device) with ARGS on
#                                         a pty, its pid added to the array devices; sets port
# The program's last output stays in last-out.txt and last-err.txt for the checks after it.
passed=0
failed=0

keep() {
  if [[ $1 == "$gyrocal" ]]; then cp out.txt last-out.txt; cp err.txt last-err.txt; fi
}
check() {
  local name=$1; shift
  if "$@" >out.txt 2>err.txt; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAIL: $name"; cat out.txt err.txt; fi
  keep "$1"
}
expect_fail() {
  local name=$1 status=$2 text=$3; shift 3
  "$@" >out.txt 2>err.txt
  local got=$?
  keep "$1"
  if [[ $got -eq $status ]] && grep -qF -- "$text" err.txt; then passed=$((passed + 1)); else
    failed=$((failed + 1)); echo "FAIL: $name (exit $got, expected $status and '$text')"; cat err.txt; fi
}

# Files read by a parser, not by grep: a check of a value fails on the value, not on its layout.
json_value() {
  python3 -c 'import json, math, sys; d = json.load(open(sys.argv[1])); print(eval(sys.argv[2]))' "$1" "$2"
}
check_json() {
  local name=$1 file=$2 condition=$3
  check "$name" python3 -c '
import json, math, sys
d = json.load(open(sys.argv[1]))
if not eval(sys.argv[2]):
    sys.exit("not true of " + sys.argv[1] + ": " + sys.argv[2])' "$file" "$condition"
}
check_csv() {
  local name=$1 file=$2 condition=$3
  check "$name" python3 -c '
import csv, math, sys
lines = [l for l in open(sys.argv[1]) if not l.startswith("#")]
rows = [{k: float(v) for k, v in r.items()} for r in csv.DictReader(lines)]
if not eval(sys.argv[2]):
    sys.exit("not true of " + sys.argv[1] + ": " + sys.argv[2])' "$file" "$condition"
}

start_device() {
  exec {feed}< <(exec python3 "$device" "$@")
  devices+=($!)
  read -r -u "$feed" port
}

need_pty() {
  if ! python3 -c 'import os, pty; m, s = pty.openpty(); os.close(m); os.close(s)' 2> /dev/null; then
    echo "$1: skipped: this machine opens no pseudo-terminal (is /dev/pts mounted?)"
    exit 77
  fi
}
