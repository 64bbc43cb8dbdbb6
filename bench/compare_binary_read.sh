#!/usr/bin/env bash
# The binary log readers against the CSV reader on the same samples, and their peak memory.
#   bench/compare_binary_read.sh BUILD_DIR [SAMPLES]
# Writes (once) one file of each format with SAMPLES samples at 1 kHz (default 3,000,000) and one
# with a tenth of them into /tmp/gyrocal-bench (or GYROCAL_BENCH_DIR), times reading each, best of
# 5 (gyrocal_binlog_bench), and measures the peak resident memory of `gyrocal convert` of each
# file with /usr/bin/time: the same for both sizes when the reader streams in constant memory.
set -euo pipefail
build=${1:-build/release}
samples=${2:-3000000}
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/binary
mkdir -p "$work"
small=$((samples / 10))
echo "--- reading, best of 5 ($samples samples)"
"$build/bench/gyrocal_binlog_bench" "$work" "$samples" 5
"$build/bench/gyrocal_binlog_bench" "$work" "$small" 1 >/dev/null
echo "--- peak memory of gyrocal convert --out /dev/null ($small and $samples samples)"
printf '%-8s %14s %14s\n' format "$small" "$samples"
for ext in csv ulg bin bag mcap db3; do
  rss() { /usr/bin/time -f '%M' "$build/gyrocal" convert --log "$work/imu-$1.$ext" --out /dev/null 2>&1 >/dev/null | tail -1; }
  printf '%-8s %11s KB %11s KB\n' "$ext" "$(rss "$small")" "$(rss "$samples")"
done
