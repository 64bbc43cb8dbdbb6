#!/usr/bin/env bash
# Runs every libFuzzer target of a sanitizer build for SECONDS each (default 60), from a seed
# corpus made of the project's own files: the built-in data, and plans, logs, means and models
# written by the build's gyrocal. New inputs found stay in BUILD/fuzz/corpus/ for the next run.
# A crash, a sanitizer report, a leak or more than 1 s on one input fails the run; the input is
# kept in BUILD/fuzz/artifacts/. Prints executions and coverage per target.
#   tests/fuzz/run.sh BUILD [SECONDS]
set -euo pipefail
build=$(cd "$1" && pwd)
seconds=${2:-60}
src=$(cd "$(dirname "$0")/../.." && pwd)
gyrocal="$build/gyrocal"
work="$build/fuzz"
seeds="$work/seeds"
rm -rf "$seeds"
mkdir -p "$seeds" "$work/corpus" "$work/artifacts"

# Seeds, from what gyrocal reads and writes.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
(
  cd "$tmp"
  export ASAN_OPTIONS=detect_leaks=0
  "$gyrocal" plan --series R5 --max-dps 75 --hold-s 12 --warmup-s 0 --out plan.json >/dev/null
  "$gyrocal" plan --rates -1,2,-3,30 --hold-s 10 --frames outer,inner --out rates.json >/dev/null
  "$gyrocal" plan --series R10 --max-dps 20 --threshold-test --zero-hold-s 30 --resolution-test 10 --out tests.json >/dev/null
  "$gyrocal" simulate --plan plan.json --device mpu6050 --seed 1 --out log.csv >/dev/null
  "$gyrocal" segment --log log.csv --out means.csv >/dev/null
  for m in linear linear-asym poly table; do "$gyrocal" fit --means means.csv --model "$m" --out "$m.json" >/dev/null 2>&1; done
  "$gyrocal" fit --means means.csv --model nn --epochs 3 --no-plots --out nn.json >/dev/null 2>&1
  "$gyrocal" simulate --static --hours 0.001 --device mpu6050 --out static.csv >/dev/null
  "$gyrocal" compensate --model table.json --in static.csv --out blind.csv >/dev/null
  "$gyrocal" plan --procedure ferraris --out ferraris.json >/dev/null
  "$gyrocal" plan --procedure multi-position --poses 12 --initial-rest-s 20 --out multi.json >/dev/null
  "$gyrocal" plan --procedure multi-position --poses 10 --initial-rest-s 5 --hold-s 1 --move-s 0.5 --out short.json >/dev/null
  "$gyrocal" simulate --plan short.json --device mpu6050 --sample-rate-hz 20 --out short.csv >/dev/null
  "$gyrocal" simulate --plan ferraris.json --device mpu6050 --sample-rate-hz 10 --out ferraris.csv >/dev/null
  "$gyrocal" plan --thermal --cycle --from-c 0 --to-c 30 --ramp-c-per-min 5 --soak-min 2 --warmup-s 0 --out thermal-plan.json >/dev/null
  "$gyrocal" simulate --plan thermal-plan.json --device mpu6050 --sample-rate-hz 10 --out thermal.csv >/dev/null
  "$gyrocal" allan --log static.csv --json allan.json >/dev/null 2>&1
  "$gyrocal" metrics --means means.csv --json metrics.json >/dev/null 2>&1
  "$gyrocal" validate --model linear.json --log log.csv --plan plan.json --json validation.json >/dev/null 2>&1 || true
  "$gyrocal" fit --thermal --log thermal.csv --out thermal.json >/dev/null
  "$gyrocal" fit --thermal --log thermal.csv --hysteresis off --degree 1 --base linear.json --out thermal-base.json >/dev/null
  "$gyrocal" plan --series R5 --max-dps 10 --hold-s 20 --warmup-s 0 --temperatures 0,30 --ramp-c-per-min 10 --soak-min 30 --out soaks-plan.json >/dev/null
  "$gyrocal" simulate --plan soaks-plan.json --device mpu6050 --sample-rate-hz 10 --out soaks.csv >/dev/null
  "$gyrocal" fit --thermal --soaks --log soaks.csv --out thermal-soaks.json >/dev/null 2>&1
)
mkdir -p "$seeds/fuzz_log_csv" "$seeds/fuzz_means_csv" "$seeds/fuzz_plan_json" "$seeds/fuzz_model_json" \
  "$seeds/fuzz_device_json" "$seeds/fuzz_paper_tables" "$seeds/fuzz_export" "$seeds/fuzz_procedure_json" \
  "$seeds/fuzz_handheld_log" "$seeds/fuzz_thermal_model" "$seeds/fuzz_capture_csv" "$seeds/fuzz_serial_lines" "$seeds/fuzz_iio_scan" \
  "$seeds/fuzz_guide_session" "$seeds/fuzz_report_inputs" "$seeds/fuzz_batch_spec"
cp "$src"/tests/data/batch/*.json "$seeds/fuzz_batch_spec/"
for seed in linear.json nn.json thermal.json allan.json metrics.json validation.json; do
  [[ -f "$tmp/$seed" ]] && head -c 16384 "$tmp/$seed" > "$seeds/fuzz_report_inputs/$seed"
done
cp "$tmp"/thermal.json "$tmp"/thermal-base.json "$tmp"/thermal-soaks.json "$seeds/fuzz_thermal_model/"
cp "$tmp"/thermal.json "$tmp"/thermal-base.json "$tmp"/thermal-soaks.json "$seeds/fuzz_export/"
cp "$tmp"/thermal.json "$seeds/fuzz_model_json/"
cp "$tmp"/thermal-plan.json "$tmp"/soaks-plan.json "$seeds/fuzz_plan_json/"
head -c 6000 "$tmp/thermal.csv" | sed '$d' > "$seeds/fuzz_log_csv/thermal.csv"
# Captures, each behind the byte that picks its layout (fuzz_capture_csv.cpp).
printf '\000-3400,0,0,16384,131,-262,0\n-3060,0,0,16384,0,0,131\n# gap\n-3000,1,1,1,1,1,1\n' > "$seeds/fuzz_capture_csv/temp-first"
printf '\0011,2,3,-3400\n4,5,6,-3399\n' > "$seeds/fuzz_capture_csv/counts"
printf '\0020,131,0,0,7\n0.01,0,131,0,8\n' > "$seeds/fuzz_capture_csv/with-t"
printf '\003gx,gy,gz,temp\n0.1,0.2,0.3,25\n0.1,0.2,0.3,25.5\n' > "$seeds/fuzz_capture_csv/header-no-t"
cp "$tmp"/ferraris.json "$tmp"/multi.json "$tmp"/short.json "$seeds/fuzz_procedure_json/"
head -c 16000 "$tmp/short.csv" | sed '$d' > "$seeds/fuzz_handheld_log/multi.csv"
head -c 16000 "$tmp/ferraris.csv" | sed '$d' > "$seeds/fuzz_handheld_log/ferraris.csv"
head -c 6000 "$tmp/log.csv" | sed '$d' > "$seeds/fuzz_log_csv/log.csv"
head -c 6000 "$tmp/static.csv" | sed '$d' > "$seeds/fuzz_log_csv/static.csv"
head -c 6000 "$tmp/blind.csv" | sed '$d' > "$seeds/fuzz_log_csv/compensated.csv"
printf 't,gx,gy,gz\r\n# a comment\r\n0,1,2,3\r\n\r\n0.01, 1.5e-3 ,+2,-3\r\n' > "$seeds/fuzz_log_csv/crlf.csv"
printf '\xef\xbb\xbft,gz,gy,gx,ax,ay,az\n0,1,2,3,0,0,9.8\n0.01,1,2,3,0,0,9.8' > "$seeds/fuzz_log_csv/bom.csv"
cp "$tmp/means.csv" "$seeds/fuzz_means_csv/"
# One capture of each serial line format (docs/recording.md), with a banner and a corrupt line.
printf 'booting\n# gyrocal-stream/1 sensor=MPU-6050 lsb_per_dps=131 lsb_per_g=16384 odr_hz=1000 temp_lsb_per_c=340 temp_offset_c=36.53\n4294967000,7,131,-655,0,8192,0,-8192,340\n704,8,0,0,0,0,0,0,0\n704,9,1,x\n' > "$seeds/fuzz_serial_lines/gyrocal.txt"
printf 'MPU6050 connection successful\na/g:\t-1638\t0\t16384\t131\t-262\t13\r\na/g:\t1\t2\n' > "$seeds/fuzz_serial_lines/i2cdevlib.txt"
printf 'Fs: 100\nGetting raw data...\n-1638,0,16384,131,-262,13\n1,2,3\n' > "$seeds/fuzz_serial_lines/tomisuarez.txt"
printf 'MPU6050 Found!\nAccelX:0.10,AccelY:-0.20,AccelZ:9.81, GyroX:0.01,GyroY:-0.02,GyroZ:0.00, Temp:24.5\n' > "$seeds/fuzz_serial_lines/adafruit.txt"
printf 'Scaled. Acc (mg) [  00012.50,  -00500.00,  01000.00 ], Gyr (DPS) [  00001.50,  -00002.00,  00000.25 ], Tmp (C) [  00025.75 ]\n' > "$seeds/fuzz_serial_lines/sparkfun.txt"
printf 't,gx,gy,gz,temp\n0.01,1.5,-2,0.25,30.5\n0.02,1.5\n' > "$seeds/fuzz_serial_lines/csv.txt"
# sequence numbers that are no counter: far past 64 bits, just past, negative
printf '# gyrocal-stream/1 lsb_per_dps=131 lsb_per_g=16384\n1,90070000000000000000000000000000000000000000,0,0,0,0,0,0,0\n2,9223372036854775808,0,0,0,0,0,0,0\n4,9223372036854775807,0,0,0,0,0,0,0\n5,0,0,0,0,0,0,0,0\n3,-2,1,1,1,1,1,1,1\n' > "$seeds/fuzz_serial_lines/seq.txt"
# a Ferraris session at 10 Hz and a short multi-position one at 20 Hz as the sketch's stream
for session in ferraris short; do
  python3 "$src/tests/support/stream_lines.py" "$tmp/$session.csv" > "$tmp/$session.lines"
  head -c 16384 "$tmp/$session.lines" > "$seeds/fuzz_guide_session/$session.txt"
done
printf 'le:s16/16>>0\nle:s16/16>>0\nbe:s12/16>>4\nle:s64/64>>0\n\001\002\003\004\005\006\000\000\001\002\003\004\005\006\007\010' > "$seeds/fuzz_iio_scan/mpu.txt"
cp "$tmp"/plan.json "$tmp"/rates.json "$tmp"/tests.json "$seeds/fuzz_plan_json/"
for m in linear linear-asym poly table nn; do
  cp "$tmp/$m.json" "$seeds/fuzz_model_json/"
  cp "$tmp/$m.json" "$seeds/fuzz_export/"
done
cp "$src"/data/devices/*.json "$seeds/fuzz_device_json/"
{
  cat "$src/data/paper/table1_outer_frame_means.csv"; printf '\0'
  cat "$src/data/paper/scale_matrix_published.csv"; printf '\0'
  cat "$src/data/paper/validation.csv"
} > "$seeds/fuzz_paper_tables/paper"

"$build/tests/fuzz/fuzz_binary_seeds" "$seeds"
# The real logs that are small enough (tests/data/logformats/), cut to the length the targets take.
head -c 16384 "$src/tests/data/logformats/mcap/cdr_test_0.mcap" > "$seeds/fuzz_mcap/cdr_test_0.mcap"
head -c 16384 "$src/tests/data/logformats/ulog/pyulog__sample_log_small.ulg" > "$seeds/fuzz_ulog/px4-head.ulg"

status=0
printf '%-22s %12s %10s %10s %8s %s\n' target executions coverage features corpus result
for target in fuzz_log_csv fuzz_means_csv fuzz_plan_json fuzz_model_json fuzz_device_json fuzz_paper_tables \
  fuzz_export fuzz_procedure_json fuzz_handheld_log fuzz_thermal_model fuzz_capture_csv fuzz_serial_lines fuzz_iio_scan fuzz_guide_session fuzz_report_inputs fuzz_batch_spec fuzz_ulog fuzz_dataflash fuzz_rosbag1 fuzz_rosbag2_sqlite3 \
  fuzz_mcap; do
  mkdir -p "$work/corpus/$target"
  log="$work/$target.log"
  set +e
  ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    "$build/tests/fuzz/$target" -max_total_time="$seconds" -timeout=1 -rss_limit_mb=2048 -max_len=16384 \
    -print_final_stats=1 -artifact_prefix="$work/artifacts/$target-" \
    "$work/corpus/$target" "$seeds/$target" >"$log" 2>&1
  rc=$?
  set -e
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  done_line=$(grep -E '^#[0-9]+.*(DONE|pulse|NEW|REDUCE)' "$log" | tail -1)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$done_line")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$done_line")
  corp=$(sed -n 's/.* corp: \([0-9]*\)\/.*/\1/p' <<<"$done_line")
  result=ok
  if [[ $rc -ne 0 ]]; then result="FAILED (see $log)"; status=1; fi
  printf '%-22s %12s %10s %10s %8s %s\n' "$target" "${runs:-?}" "${cov:-?}" "${ft:-?}" "${corp:-?}" "$result"
  if [[ $rc -ne 0 ]]; then grep -E 'ERROR|SUMMARY|runtime error|Test unit written|terminate|what\(\)' "$log" | head -8; fi
done
exit $status
