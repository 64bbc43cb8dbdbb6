#!/usr/bin/env bash
# End-to-end test of the binary log readers through the program: convert, allan, compensate,
# segment and fit on the real PX4 ULog and MCAP files in tests/data/logformats, and on the
# ArduPilot, ROS 1 and rosbag2 files of ../shared/logformats when that folder is there; and the
# refusals, which leave no output behind.
#   tests/e2e/logformats_test.sh GYROCAL DATA_DIR [SHARED_DIR]
set -u
harness="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/harness.sh"
gyrocal="$1"
data="$2"
shared="${3:-}"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"
ulg="$data/ulog/pyulog__sample_log_small.ulg"
old="$data/ulog/pyulog__sample_appended_multiple.ulg"

check "convert a ULog" "$gyrocal" convert --log "$ulg" --out gyro.csv
check "the raw topic is named" grep -q "reading sensor_gyro instance 0" last-err.txt
check "the clock is named" grep -q "time from timestamp_sample" last-err.txt
check "the unit conversion is named" grep -q "converted from rad/s to deg/s" last-err.txt
check "the other topics are listed" grep -q "also in the log: sensor_combined (processed)" last-err.txt
check "the columns" test "$(grep -v '^#' gyro.csv | head -1)" = "t,gx,gy,gz,ax,ay,az,temp"
check "the accelerometer from sensor_accel" grep -q "ax,ay,az (m/s^2) from sensor_accel instance 0" last-err.txt
check "six samples" test "$(grep -vc '^#' gyro.csv)" -eq 7
check "first sample in deg/s" grep -q "^21.311647,-2.36649961107709" gyro.csv
check "instance 2" "$gyrocal" convert --log "$ulg" --instance 2 --out gyro2.csv
check "instance 2's temperature" grep -q ",29.62611198425293$" gyro2.csv
cp "$ulg" looks-like.csv
check "told by its bytes, not its name" "$gyrocal" convert --log looks-like.csv --out named.csv
check "same rows" cmp <(grep -v '^#' gyro.csv) <(grep -v '^#' named.csv)
check "a processed topic" "$gyrocal" convert --log "$ulg" --topic sensor_combined --out combined.csv
check "warned as processed" grep -q "warning: sensor_combined is calibrated" last-err.txt
check "accelerometer columns" test "$(grep -v '^#' combined.csv | head -1)" = "t,gx,gy,gz,ax,ay,az"
expect_fail "no raw topic in an old log" 1 "sensor_combined (2373 messages, processed)" \
  "$gyrocal" convert --log "$old" --out x.csv
expect_fail "a topic not there" 1 "the log does not hold this topic" \
  "$gyrocal" convert --log "$old" --topic vehicle_imu --out x.csv
expect_fail "not a gyro topic" 1 "not a gyro topic gyrocal reads" "$gyrocal" convert --log "$ulg" --topic battery --out x.csv
expect_fail "an instance not there" 1 "its instances: 0 (6 messages), 1 (6 messages), 2 (6 messages)" \
  "$gyrocal" convert --log "$ulg" --instance 7 --out x.csv
expect_fail "counts flags are for CSV" 2 "are for CSV logs" \
  "$gyrocal" convert --log "$ulg" --lsb-per-dps 131 --out x.csv
check "no output left by the refusals" test ! -e x.csv
head -c 500000 "$ulg" > cut.ulg
check "a cut-off ULog" "$gyrocal" convert --log cut.ulg --topic sensor_combined --out cut.csv
check "warned of the cut" grep -q "the log ends at byte offset 500000" last-err.txt
check "read up to the cut" test "$(grep -vc '^#' cut.csv)" -gt 100
check "allan of a ULog" "$gyrocal" allan --log "$ulg" --topic sensor_combined --json allan.json
check_json "allan gives the three axes" allan.json "all(d[a]['unit'] == 'deg/s' and d[a]['samples'] > 0 for a in ('gx', 'gy', 'gz'))"
check "the ULog's start gap is split off" grep -q "1 gap" last-out.txt
# compensate: a model from the simulator, applied to the real log's raw topic.
check "plan" "$gyrocal" plan --series R5 --max-dps 75 --hold-s 12 --warmup-s 0 --out plan.json
check "simulate" "$gyrocal" simulate --plan plan.json --device mpu6050 --seed 2 --out sim.csv
check "fit" "$gyrocal" fit --log sim.csv --model linear --out lin.json
check "compensate a ULog" "$gyrocal" compensate --model lin.json --in "$ulg" --out comp.csv
check "six compensated rows" test "$(grep -vc '^#' comp.csv)" -eq 7
expect_fail "segment names what is missing" 1 "the log has no true-rate columns" "$gyrocal" segment --log "$ulg" --out means.csv
check "no means written" test ! -e means.csv
expect_fail "an MCAP without Imu" 1 "no sensor_msgs/msg/Imu topic in the file; its topics are: /test_topic" \
  "$gyrocal" convert --log "$data/mcap/cdr_test_0.mcap" --out x.csv

if [[ -n "$shared" && -d "$shared" ]]; then
  bin="$shared/ardupilot_dataflash/pymavlink__test.BIN"
  check "convert DataFlash" "$gyrocal" convert --log "$bin" --out df.csv
  check "DataFlash columns" test "$(grep -v '^#' df.csv | head -1)" = "t,gx,gy,gz,ax,ay,az,temp"
  check "45 IMU records" test "$(grep -vc '^#' df.csv)" -eq 46
  check "the cut record is warned of" grep -q "the log ends at byte offset 65536" last-err.txt
  check "IMU2 as instance 1" "$gyrocal" convert --log "$bin" --instance 1 --out df2.csv
  check "IMU2's first rate" grep -q "^81.794643,-6.3554" df2.csv
  bag="$shared/rosbag1/plotjuggler__tilt_laser.bag"
  check "convert a ROS 1 bag" "$gyrocal" convert --log "$bag" --out bag.csv
  check "356 Imu messages" test "$(grep -vc '^#' bag.csv)" -eq 357
  check "allan of the bag, with the noise file" "$gyrocal" allan --log "$bag" --topic /imu_data --rate-hz 20 --kalibr imu.yaml
  check "the noise file names the bag's topic" grep -q "rostopic: /imu_data" imu.yaml
  expect_fail "a topic of another type" 1 "the topic is sensor_msgs/LaserScan, expected sensor_msgs/Imu" \
    "$gyrocal" convert --log "$bag" --topic /scan --out x.csv
  cp -r "$shared/rosbag2_sqlite3/plotjuggler__rosbag2_test/rosbag2_test" bag2
  check "convert a rosbag2 folder" "$gyrocal" convert --log bag2 --out bag2.csv
  check "1565 Imu messages" test "$(grep -vc '^#' bag2.csv)" -eq 1566
  check "nothing created beside the database" test "$(ls bag2 | tr '\n' ' ')" = "metadata.yaml rosbag2_test_0.db3 "
else
  echo "skipped: the ArduPilot DataFlash, ROS 1 and rosbag2 sqlite3 files (../shared/logformats is not beside the project)"
fi

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
