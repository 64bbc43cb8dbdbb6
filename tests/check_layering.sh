#!/usr/bin/env bash
# The dependency rule of gyrocal's stages (docs/architecture.md), checked from the include lines.
#
#   tests/check_layering.sh [ROOT]       ROOT: the source tree, by default this one
#
# Each folder of include/gyrocal/ and of src/ is a stage. A file of a stage may include gyrocal
# headers of the stages listed for it below and no others, and a private header only from its
# own folder of src/. runtime/ may include the standard library and its own files alone (it must
# build for a chip with nothing else), and the library may not include apps/. Prints every broken include as
# FILE:LINE: STAGE may not include WHAT, and exits 1 when there is one.
set -euo pipefail
root=${1:-$(cd "$(dirname "$0")/.." && pwd)}

# What each stage may include, itself included. Lower stages never name higher ones.
declare -A allowed=(
  [core]="core"
  [plan]="core plan"
  [log]="core log"
  [sim]="core plan log sim"
  [segment]="core plan log segment"
  [noise]="core log noise"
  [models]="core plan log segment runtime models"
  [evaluate]="core plan log sim segment models evaluate"
  [deploy]="core plan log segment models runtime deploy"
  [report]="core plan log segment models evaluate noise report"
  [paper]="core plan log sim segment models evaluate noise report paper"
  [acquire]="core acquire"
  [guide]="core plan log segment runtime models acquire guide"
  [batch]="core plan log segment runtime models evaluate deploy noise report batch"
  [runtime]=""
)
# Standard C headers runtime/ may use besides the C++ ones (which have no extension).
c_headers=" stdint.h stddef.h stdbool.h math.h float.h limits.h string.h "

broken=0
report() { echo "$1"; broken=$((broken + 1)); }

checked=0
for base in include/gyrocal src; do
  [[ -d $root/$base ]] || continue
  for dir in "$root/$base"/*/; do
    stage=$(basename "$dir")
    if [[ -z ${allowed[$stage]+set} ]]; then
      report "$base/$stage: a folder that is not a stage (add it to tests/check_layering.sh and docs/architecture.md)"
      continue
    fi
    while IFS= read -r -d '' file; do
      checked=$((checked + 1))
      rel=${file#"$root/"}
      n=0
      while IFS= read -r line; do
        n=$((n + 1))
        [[ $line =~ ^[[:space:]]*#[[:space:]]*include[[:space:]]*([\"\<])([^\"\>]+)[\"\>] ]] || continue
        kind=${BASH_REMATCH[1]} what=${BASH_REMATCH[2]}
        if [[ $stage == runtime ]]; then
          if [[ $kind == '"' && $what == gyrocal/runtime/* ]]; then
            :  # its own files (kernels.inc)
          elif [[ $kind == '"' ]]; then
            report "$rel:$n: runtime may include the standard library only, not \"$what\""
          elif [[ $what == */* || ( $what == *.* && $c_headers != *" $what "* ) ]]; then
            report "$rel:$n: runtime may include the standard library only, not <$what>"
          fi
          continue
        fi
        [[ $kind == '"' ]] || continue
        if [[ $what == gyrocal/*/* ]]; then
          target=${what#gyrocal/}
          target=${target%%/*}
          if [[ " ${allowed[$stage]} " != *" $target "* ]]; then
            report "$rel:$n: $stage may not include $what"
          fi
        elif [[ $what == gyrocal/* ]]; then
          report "$rel:$n: $what is outside every stage folder"
        elif [[ $base == src && -f $dir/$what && $what != */* ]]; then
          :  # a private header beside the file
        else
          report "$rel:$n: $stage may not include \"$what\" (only gyrocal/STAGE/... or a private header of its own folder)"
        fi
      done <"$file"
    done < <(find "$dir" -type f \( -name '*.hpp' -o -name '*.cpp' -o -name '*.h' -o -name '*.inc' \) -print0)
  done
done

if [[ $checked -eq 0 ]]; then
  echo "check_layering: no source files under $root"
  exit 1
fi
if [[ $broken -gt 0 ]]; then
  echo "check_layering: $broken broken include(s) in $checked files"
  exit 1
fi
echo "check_layering: $checked files, every include within its stage's dependencies"
