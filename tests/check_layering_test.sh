#!/usr/bin/env bash
# The layering check must refuse what it is there to refuse: a lower stage including a higher
# one, runtime/ including gyrocal or a non-standard header, and a folder that is no stage.
set -u
check=$(dirname "$0")/check_layering.sh
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
passed=0
failed=0
expect() {  # expect NAME STATUS TEXT: the check of $dir/tree exits STATUS and prints TEXT
  local out status
  out=$("$check" "$dir/tree" 2>&1)
  status=$?
  if [[ $status -eq $2 ]] && grep -qF -- "$3" <<<"$out"; then passed=$((passed + 1)); else
    failed=$((failed + 1)); echo "FAIL: $1 (exit $status)"; echo "$out"; fi
}
tree() {  # tree FILE TEXT: a fresh tree with one file
  rm -rf "$dir/tree"
  mkdir -p "$dir/tree/$(dirname "$1")"
  printf '%s\n' "$2" >"$dir/tree/$1"
}

tree include/gyrocal/segment/plateau.hpp '#include "gyrocal/core/stats.hpp"'
expect "a lower stage is allowed" 0 "every include within"
tree include/gyrocal/core/stats.hpp '#include "gyrocal/models/model.hpp"'
expect "core including models" 1 "include/gyrocal/core/stats.hpp:1: core may not include gyrocal/models/model.hpp"
tree src/sim/simulate.cpp '  #  include "gyrocal/segment/segment.hpp"'
expect "a sibling stage" 1 "sim may not include gyrocal/segment/segment.hpp"
tree include/gyrocal/runtime/compensator.hpp $'#include <cstdint>\n#include <stdint.h>\n#include "gyrocal/core/error.hpp"'
expect "runtime including gyrocal" 1 "runtime may include the standard library only, not \"gyrocal/core/error.hpp\""
tree include/gyrocal/runtime/compensator.hpp '#include <Eigen/Core>'
expect "runtime including Eigen" 1 "runtime may include the standard library only, not <Eigen/Core>"
tree src/models/linear.cpp '#include "progress.hpp"'
expect "the library including an apps/ header" 1 "models may not include \"progress.hpp\""
tree include/gyrocal/gui/window.hpp '#include <string>'
expect "a folder that is no stage" 1 "include/gyrocal/gui: a folder that is not a stage"
tree include/gyrocal/models/model.hpp '#include "gyrocal/error.hpp"'
expect "a header outside the stage folders" 1 "gyrocal/error.hpp is outside every stage folder"

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
