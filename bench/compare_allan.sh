#!/usr/bin/env bash
# Overlapping Allan deviation, octave taus: gyrocal against the obvious numpy cumulative-sum
# version (Debian's python3-numpy), on the same numbers for agreement and on 10 million samples
# for speed.  bench/compare_allan.sh BUILD_DIR
set -euo pipefail
build=${1:-build/release}
gyrocal="$build/gyrocal"
here=$(dirname "$0")
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/allan
mkdir -p "$work"
echo "--- agreement on a 30-minute static log"
"$gyrocal" simulate --static --hours 0.5 --device mpu6050 --out "$work/static.csv" >/dev/null
"$gyrocal" allan --log "$work/static.csv" --json "$work/static.json" >/dev/null
/usr/bin/python3 "$here/allan_numpy.py" check "$work/static.csv" "$work/static.json"
echo "--- numpy, 10 million samples"
/usr/bin/python3 "$here/allan_numpy.py" speed 10000000
echo "--- gyrocal, 10 million samples (in memory, as numpy)"
"$build/bench/gyrocal_bench" --benchmark_filter='BM_Allan' --benchmark_min_time=1
