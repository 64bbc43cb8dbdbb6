#!/usr/bin/env bash
# gyrocal fit --procedure multi-position against the same method written with numpy and scipy
# (bench/multiposition_scipy.py, Debian's python3-scipy) on the same simulated 36-pose session and
# the same static intervals: the time of each whole command and the K each finds.
#   bench/compare_multiposition.sh BUILD_DIR
set -euo pipefail
build=${1:-build/release}
gyrocal="$build/gyrocal"
here=$(dirname "$0")
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/multiposition
mkdir -p "$work"
"$gyrocal" plan --procedure multi-position --out "$work/multi.json" >/dev/null
"$gyrocal" simulate --plan "$work/multi.json" --device mpu6050 --seed 1 --out "$work/session.csv" >/dev/null
"$gyrocal" fit --procedure multi-position --log "$work/session.csv" --intervals "$work/intervals.csv" \
  --out "$work/model.json" > "$work/fit.txt" 2>&1
echo "--- gyrocal"
grep -A4 "^  K:" "$work/fit.txt" | head -4
hyperfine --warmup 1 --runs 5 -N "$gyrocal fit --procedure multi-position --log $work/session.csv --out $work/m2.json" 2>/dev/null |
  grep -E "Time|Range"
echo "--- numpy and scipy, the same intervals"
/usr/bin/python3 "$here/multiposition_scipy.py" "$work/session.csv" "$work/intervals.csv"
