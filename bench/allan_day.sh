#!/usr/bin/env bash
# A 24-hour static log at 1 kHz (86.4 million samples, about 5 GB of CSV) through gyrocal allan:
# wall time and peak memory. Needs about 6 GB of free disk in GYROCAL_BENCH_DIR (/tmp by default).
#   bench/allan_day.sh BUILD_DIR
set -euo pipefail
build=${1:-build/release}
gyrocal="$build/gyrocal"
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/allan-day
mkdir -p "$work"
log="$work/day.csv"
/usr/bin/time -f "simulate: wall_s %e max_rss_kb %M" \
  "$gyrocal" simulate --static --hours 24 --sample-rate-hz 1000 --device mpu6050 --out "$log"
ls -l "$log" | awk '{printf "log: %.2f GB\n", $5 / 1e9}'
/usr/bin/time -f "allan: wall_s %e max_rss_kb %M" \
  "$gyrocal" allan --log "$log" --json "$work/day.json" --kalibr "$work/imu.yaml" | tail -22
rm -f "$log"
