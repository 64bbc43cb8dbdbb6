# The checks the end-to-end scripts share, sourced by them after they set gyrocal (the program)
# and moved into their work folder. Counts passed and failed; each script prints the totals.
#   check NAME COMMAND...                 the command must succeed
#   expect_fail NAME STATUS TEXT COMMAND... the command must exit STATUS with TEXT on stderr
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
