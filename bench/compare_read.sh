#!/usr/bin/env bash
# Side-by-side: reading a 10-million-row log with gyrocal and with pandas.read_csv, compensating
# it against reading and writing it, and the wall time of `gyrocal demo`.
#   bench/compare_read.sh BUILD_DIR
# Needs Debian's python3-pandas and hyperfine (scripts/install-deps --bench).
set -euo pipefail
build=${1:-build/release}
gyrocal="$build/gyrocal"
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}
mkdir -p "$work"
log="$work/ten-million.csv"
if [[ ! -f "$log" ]]; then
  # 69 steps of 1440 s on the three frames at 100 Hz: about 10 million rows, 450 MB.
  "$gyrocal" plan --series R5 --max-dps 75 --hold-s 1440 --out "$work/long-plan.json" >/dev/null
  "$gyrocal" simulate --plan "$work/long-plan.json" --device mpu6050 --seed 1 --out "$log"
fi
echo "log: $log, $(du -m "$log" | cut -f1) MB, $(($(wc -l < "$log") - 2)) rows"
cat "$log" > /dev/null  # in the page cache for both readers
echo "--- gyrocal (best of 3)"
"$build/bench/gyrocal_read_bench" "$log" 3
echo "--- pandas (best of 3)"
/usr/bin/python3 "$(dirname "$0")/pandas_read.py" "$log" 3
echo "--- compensate the whole log (hyperfine)"
"$gyrocal" fit --log "$log" --out "$work/linear.json" >/dev/null
hyperfine --warmup 1 --runs 3 "$gyrocal compensate --model $work/linear.json --in $log --out $work/compensated.csv"
echo "--- gyrocal demo (hyperfine)"
hyperfine --warmup 1 --runs 5 "$gyrocal demo --out $work/demo --seed 1"
