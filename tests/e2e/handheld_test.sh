#!/usr/bin/env bash
# End-to-end test of calibration without a rate table: plan --procedure, simulate of a hand-held
# session, fit --procedure (detected and annotated), the turn test, compensate with the
# accelerometer, compare-procedures, on simulated sessions and on the real MPU-6050 recordings in
# tests/data/mpu6050-hand; and the refusals, which leave no output behind.
set -u
harness="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/harness.sh"
gyrocal="$1"
real="$2"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"
within() { awk -v a="$1" -v b="$2" -v t="$3" 'BEGIN{d=a-b; if (d<0) d=-d; exit !(d<=t)}'; }

# The procedures and their instructions.
check "plan ferraris" "$gyrocal" plan --procedure ferraris --out fer.json
check_json "ferraris: three turns of +360 deg about z, x, y" fer.json "[(s['axis'], s['angle_deg']) for s in d['steps'] if s['kind'] == 'turn'] == [('z', 360), ('x', 360), ('y', 360)]"
check "ferraris: the sign convention is printed" grep -q "counter-clockwise seen from above" last-out.txt
check "ferraris: faces named" grep -q "x_a: rest 5 s with the -x axis pointing up" last-out.txt
check "plan clockwise turns" "$gyrocal" plan --procedure ferraris --turn-deg -360 --out fer-cw.json
check "clockwise instructions" grep -q "turn it 360 deg clockwise" last-out.txt
check "plan multi-position" "$gyrocal" plan --procedure multi-position --poses 36 --out mp.json
check_json "multi-position: 37 rests" mp.json "sum(s['kind'] == 'rest' for s in d['steps']) == 37"
expect_fail "unknown procedure" 2 "ferraris" "$gyrocal" plan --procedure tumble --out x.json
expect_fail "turn too small" 2 "--turn-deg" "$gyrocal" plan --procedure ferraris --turn-deg 5 --out x.json
check "no plan written on failure" test ! -e x.json

# Hand-held sessions, reproducible.
check "simulate ferraris" "$gyrocal" simulate --plan fer.json --device mpu6050 --seed 3 --out fer.csv
check "the log has the accelerometer" grep -q "^t,gx,gy,gz,ax,ay,az,temp$" fer.csv
check "simulate again" "$gyrocal" simulate --plan fer.json --device mpu6050 --seed 3 --out fer2.csv
check "same seed, same bytes" cmp fer.csv fer2.csv
check "simulate multi-position" "$gyrocal" simulate --plan mp.json --device mpu6050 --seed 4 --out mp.csv
check "simulate clockwise" "$gyrocal" simulate --plan fer-cw.json --device mpu6050 --seed 3 --out fer-cw.csv
expect_fail "a device without accelerometer" 2 "no accelerometer" "$gyrocal" simulate --plan fer.json --device paper --out y.csv
check "no log written on failure" test ! -e y.csv

# Fits on simulated sessions: the truth of the mpu6050 profile is K_xx 1.015, b_x -1.84 deg/s.
check "fit ferraris" "$gyrocal" fit --procedure ferraris --log fer.csv --out fer-model.json --intervals fer-iv.csv
check "9 rests found" grep -q "fer.csv: 9 static intervals found" last-out.txt
check "three turns reported" test "$(grep -cE '^[xyz]_rot ' last-out.txt)" -eq 3
check "intervals written" test "$(wc -l < fer-iv.csv)" -eq 10
check_json "model has the accelerometer" fer-model.json "len(d['accel']['K']) == 3 and len(d['accel']['bias_mps2']) == 3"
check_json "ferraris K_xx" fer-model.json "abs(d['K'][0][0] - 1.015) <= 0.003"
check "fit clockwise, --turn-deg left at +360" "$gyrocal" fit --procedure ferraris --log fer-cw.csv --out fer-cw-model.json
check "the direction is read from the data" grep -q "the data's direction is used" last-err.txt
check "fit multi-position" "$gyrocal" fit --procedure multi-position --log mp.csv --out mp-model.json
check "37 poses" grep -q "multi-position procedure, 37 poses" last-out.txt
check "standard errors printed" grep -q "+-" last-out.txt

# A hand annotation: the detected rests by name, and the turns between the repeated faces.
awk -F, 'NR > 1 { f[NR-1] = $1; l[NR-1] = $2 } END {
  split("z_p z_p z_a x_p x_p x_a y_p y_p y_a", n, " ");
  printf "{\"z_p\": [%d, %d], \"z_rot\": [%d, %d], \"z_a\": [%d, %d], \"x_p\": [%d, %d], \"x_rot\": [%d, %d], ", f[1], l[1], l[1], f[2], f[3], l[3], f[4], l[4], l[4], f[5];
  printf "\"x_a\": [%d, %d], \"y_p\": [%d, %d], \"y_rot\": [%d, %d], \"y_a\": [%d, %d]}\n", f[6], l[6], f[7], l[7], l[7], f[8], f[9], l[9] }' fer-iv.csv > parts.json
check "fit with --parts" "$gyrocal" fit --procedure ferraris --log fer.csv --parts parts.json --out fer-parts.json
check "the annotation is used" grep -q "the poses and turns are the --parts annotation" last-out.txt
check_json "annotated K_xx" fer-parts.json "abs(d['K'][0][0] - 1.015) <= 0.003"
echo '{"x_up": [0, 10]}' > bad-parts.json
expect_fail "a part with a bad name" 2 "x_p, x_a" "$gyrocal" fit --procedure ferraris --log fer.csv --parts bad-parts.json --out z.json
# H63 (campaign 2): a key given twice is refused, naming it, not the last one taken.
sed 's/"z_a"/"z_p"/' parts.json > twice-parts.json
expect_fail "a part named twice" 1 'the key "z_p" appears twice' "$gyrocal" fit --procedure ferraris --log fer.csv --parts twice-parts.json --out z.json
# H64 (campaign 2): a rest too short to average the noise is refused, not fitted with warnings.
python3 - parts.json short-parts.json <<'PY'
import json, sys
parts = json.load(open(sys.argv[1]))
parts["z_p"] = [parts["z_p"][0], parts["z_p"][0] + 1]
json.dump(parts, open(sys.argv[2], "w"))
PY
expect_fail "a rest of 2 rows" 1 "has 2 rows: a rest needs 10 samples" "$gyrocal" fit --procedure ferraris --log fer.csv --parts short-parts.json --out z.json
echo '{"x_p": [0, 999999]}' > far-parts.json
expect_fail "a part beyond the log" 1 "ends at row 999999" "$gyrocal" fit --procedure ferraris --log fer.csv --parts far-parts.json --out z.json
cut -d, -f1-4 mp.csv > gyro-only.csv
expect_fail "a log without the accelerometer" 1 "ax,ay,az" "$gyrocal" fit --procedure multi-position --log gyro-only.csv --out z.json
check "no model written on failure" test ! -e z.json

# The real MPU-6050: calibrate from its multi-position session, check on its 90 deg turn.
cp "$real/multipos_calibration.csv" session.csv
sum_before=$(cksum < session.csv)
check "fit the real session" "$gyrocal" fit --procedure multi-position --log session.csv --out real.json
check "the input is unchanged" test "$(cksum < session.csv)" = "$sum_before"
check "10 rests in the real session" grep -q "session.csv: 10 static intervals found" last-out.txt
check "fewer poses than recommended: a warning" grep -q "9 poses after the initial rest; 12 or more are recommended" last-err.txt
check "saturated motions are left out" grep -q "saturates the gyro" last-err.txt
check "the short session's scale uncertainty is shown" grep -q "scale is uncertain by" last-err.txt
before=$(grep "gravity magnitude SD" last-out.txt | sed 's/.*poses \([0-9.]*\) m.s.2 raw, \([0-9.]*\) m.s.2 calibrated/\1 \2/')
check "gravity tighter after calibration" awk -v b="${before% *}" -v a="${before#* }" 'BEGIN{exit !(a < b / 100)}'
check "turn test" "$gyrocal" validate --model real.json --log "$real/rot_90deg_x.csv" --turn-deg 90 --json turns.json
check_json "one turn, judged against 90 deg" turns.json "d['format'] == 'gyrocal.turns/1' and d['expected_deg'] == 90 and len(d['turns']) == 1"
check_json "raw gyro far from 90 deg" turns.json "d['turns'][0]['raw']['angle_deg'] < 70"
check_json "calibrated gyro within 4 deg of 90" turns.json "abs(d['turns'][0]['compensated']['error_deg']) <= 4"
check "the table says the same" grep -qF "$(json_value turns.json "'%.3f' % d['turns'][0]['compensated']['angle_deg']")" last-out.txt
check_json "the rests' gravity, raw and calibrated" turns.json "(r := d['rests'][0])['start_s'] < 0.005 and abs(r['end_s'] - 14.72) < 0.005 and 8.9549 <= r['gravity_raw_mps2'] < 8.9560 and 9.8195 <= r['gravity_calibrated_mps2'] < 9.83"
check "compensate a real static log" "$gyrocal" compensate --model real.json --in "$real/static_test_100s.csv" --out comp.csv
check_csv "compensated gravity magnitude near g" comp.csv "9.78 < sum(math.hypot(r['ax'], r['ay'], r['az']) for r in rows) / len(rows) < 9.84"
check_csv "compensated gyro near zero at rest" comp.csv "abs(sum(r['gx'] for r in rows) / len(rows)) < 0.05"

# Raw counts: the same session as the source wrote it (counts / 131, counts / 16384 g).
awk -F, 'NR==1{print; next} {printf "%s,%.0f,%.0f,%.0f,%.0f,%.0f,%.0f\n", $1, $2*131, $3*131, $4*131, $5*16384/9.80665, $6*16384/9.80665, $7*16384/9.80665}' session.csv > counts.csv
check "fit from counts" "$gyrocal" fit --procedure multi-position --log counts.csv --lsb-per-dps 131 --accel-lsb-per-g 16384 --out counts.json
check_json "counts give the same K" counts.json "all(abs(a - b) <= 1e-4 for ra, rb in zip(d['K'], $(json_value real.json "d['K']")) for a, b in zip(ra, rb))"
expect_fail "counts read as m/s^2" 1 "raw counts? give --accel-lsb-per-g" "$gyrocal" fit --procedure multi-position --log counts.csv --lsb-per-dps 131 --out z.json
expect_fail "counts told as counts" 1 "Raw counts? give --lsb-per-dps" "$gyrocal" fit --procedure multi-position --log counts.csv --accel-lsb-per-g 16384 --intervals iv.csv --out z.json
check "the intervals are written although the fit is refused" test -s iv.csv
check "and no model" test ! -e z.json
expect_fail "--accel-lsb-per-g without accelerometer" 2 "no ax,ay,az" "$gyrocal" compensate --model real.json --in gyro-only.csv --accel-lsb-per-g 16384 --out z.csv
check "no log written on failure" test ! -e z.csv

# The chip's filter setting.
check "simulate with DLPF mode 0" "$gyrocal" simulate --static --hours 0.01 --device mpu6050 --dlpf-mode 0 --out dlpf0.csv
expect_fail "an unknown DLPF mode" 2 "expected one of 0 (256 Hz)" "$gyrocal" simulate --static --hours 0.01 --device mpu6050 --dlpf-mode 9 --out w.csv
expect_fail "a filter too wide for the internal rate" 2 "--dlpf-hz" "$gyrocal" simulate --static --hours 0.01 --device mpu6050 --dlpf-hz 600 --out w.csv

# Which procedure recovers what.
check "compare-procedures" "$gyrocal" compare-procedures --seeds 2 --hold-s 10
check "the table has every parameter" test "$(grep -cE '^\| (gyro|accel) ' last-out.txt)" -eq 6

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
