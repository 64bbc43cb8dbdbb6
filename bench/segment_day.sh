#!/usr/bin/env bash
# Segmentation in bounded memory: a 24-hour log at 1 kHz (86 million rows, 69 plateaus of the R5
# series to 75 deg/s), segmented from its true-rate columns and, with those columns removed, by
# plan timing: wall time and peak memory of each. Needs about 8 GB of free disk in
# GYROCAL_BENCH_DIR (/tmp by default); the logs are removed at the end.
#   bench/segment_day.sh BUILD_DIR
set -euo pipefail
build=${1:-build/release}
gyrocal="$build/gyrocal"
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/segment-day
mkdir -p "$work"
trap 'rm -f "$work/day.csv" "$work/day-no-rate.csv"' EXIT
"$gyrocal" plan --series R5 --max-dps 75 --hold-s 1240 --out "$work/plan.json" | head -1
"$gyrocal" simulate --plan "$work/plan.json" --device mpu6050 --sample-rate-hz 1000 --seed 1 --out "$work/day.csv"
grep -v '^#' "$work/day.csv" | cut -d, -f1-4,8- > "$work/day-no-rate.csv"  # t,gx,gy,gz,temp
ls -l "$work/day.csv" "$work/day-no-rate.csv" | awk '{printf "%s: %.2f GB\n", $9, $5 / 1e9}'
/usr/bin/time -f "segment, true-rate columns: wall_s %e max_rss_kb %M" \
  "$gyrocal" segment --log "$work/day.csv" --plan "$work/plan.json" --out "$work/means-rate.csv" >/dev/null
/usr/bin/time -f "segment, plan timing: wall_s %e max_rss_kb %M" \
  "$gyrocal" segment --log "$work/day-no-rate.csv" --plan "$work/plan.json" --out "$work/means-plan.csv" >/dev/null
