#!/usr/bin/env bash
# Builds the Arduino sketch with arduino-mk into OBJDIR, its compiler's output kept in
# OBJDIR/build.log and shown only when the build fails.
#   tests/avr/build_sketch.sh SKETCH_DIR OBJDIR [SETTING=VALUE ...]
set -uo pipefail
sketch=$1 objdir=$2
shift 2
mkdir -p "$objdir"
if ! make -s -C "$sketch" OBJDIR="$objdir" "$@" > "$objdir/build.log" 2>&1; then
  cat "$objdir/build.log" >&2
  exit 1
fi
