#!/usr/bin/env bash
# The code's habits, checked: every source formatted by .clang-format, and clang-tidy's checks of
# .clang-tidy (naming, definitions in headers, use after move, ...) clean over every translation
# unit of the build.
#
#   tests/lint.sh SOURCE_DIR BUILD_DIR     BUILD_DIR: a build with compile_commands.json
set -uo pipefail
src=$1
build=$2
cd "$src"
status=0
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' 2>/dev/null || find apps bench include src tests -name '*.[ch]pp')
if ! clang-format --dry-run -Werror "${files[@]}" 2>/tmp/gyrocal-format.$$; then
  echo "lint: files not formatted by .clang-format (clang-format -i FILE):"
  grep -E '^[^ ]+:[0-9]+:[0-9]+: (error|warning)' /tmp/gyrocal-format.$$ | cut -d: -f1 | sort -u
  status=1
fi
rm -f /tmp/gyrocal-format.$$
[[ -f $build/compile_commands.json ]] || { echo "lint: no $build/compile_commands.json"; exit 1; }
units=()
for f in "${files[@]}"; do [[ $f == *.cpp && $f != tests/package/consumer/* ]] && units+=("$f"); done
if ! printf '%s\n' "${units[@]}" | xargs -P "$(nproc)" -n 4 clang-tidy -p "$build" --quiet >/tmp/gyrocal-tidy.$$ 2>&1; then
  grep -E 'error:|warning:' /tmp/gyrocal-tidy.$$ | sort -u
  status=1
fi
rm -f /tmp/gyrocal-tidy.$$
[[ $status -eq 0 ]] && echo "lint: ${#files[@]} files formatted, ${#units[@]} translation units clean under clang-tidy"
exit $status
