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
/usr/bin/time -f "pandas peak memory: max_rss_kb %M" /usr/bin/python3 "$(dirname "$0")/pandas_read.py" "$log" 1 >/dev/null
echo "--- compensate the whole log (hyperfine)"
"$gyrocal" fit --log "$log" --out "$work/linear.json" >/dev/null
# The output is removed before each run: replacing a file of the same size would add the kernel's
# freeing of the old one's pages to every run.
hyperfine --warmup 1 --runs 5 --prepare "rm -f $work/compensated.csv" \
  "$gyrocal compensate --model $work/linear.json --in $log --out $work/compensated.csv"
"$gyrocal" fit --log "$log" --model nn --out "$work/nn.json" --no-plots >/dev/null
hyperfine --warmup 1 --runs 5 --prepare "rm -f $work/compensated.csv" \
  "$gyrocal compensate --model $work/nn.json --in $log --out $work/compensated.csv"
echo "--- segment the whole log, streamed: from the true-rate columns, then by plan timing"
/usr/bin/time -f "true-rate columns: wall_s %e max_rss_kb %M" \
  "$gyrocal" segment --log "$log" --plan "$work/long-plan.json" --out "$work/means-rate.csv" >/dev/null
grep -v '^#' "$log" | cut -d, -f1-4,8- > "$work/no-rate.csv"  # t,gx,gy,gz,temp
/usr/bin/time -f "plan timing: wall_s %e max_rss_kb %M" \
  "$gyrocal" segment --log "$work/no-rate.csv" --plan "$work/long-plan.json" --out "$work/means-plan.csv" >/dev/null
rm -f "$work/no-rate.csv"
echo "--- gyrocal demo (hyperfine)"
hyperfine --warmup 1 --runs 5 "$gyrocal demo --out $work/demo --seed 1"
