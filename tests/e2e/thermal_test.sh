#!/usr/bin/env bash
# End-to-end test of temperature: plan --thermal, a simulated chamber cycle, fit --thermal (alone
# and in front of a rate-table model), validate --thermal on a second seed, compensate with the
# temp column, the PX4 and ArduPilot thermal parameters, a serial capture read by --columns and
# --rate-hz; and every refusal, which leaves no output behind.
set -u
harness="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/harness.sh"
gyrocal="$1"
real="$2"
logs="$3"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"

# The session and its instructions.
check "plan a cycle" "$gyrocal" plan --thermal --cycle --from-c -10 --to-c 40 --ramp-c-per-min 2 --soak-min 10 --out cycle.json
check_json "the chamber's schedule" cycle.json "d['kind'] == 'thermal' and [p['temp_c'] for p in d['ambient']] == [-10, -10, 40, 40, -10, -10]"
check "the instructions name the soak" grep -q "soak unpowered at -10 deg C" last-out.txt
check "simulate seed 1" "$gyrocal" simulate --plan cycle.json --device mpu6050 --seed 1 --out c1.csv
check "simulate seed 2" "$gyrocal" simulate --plan cycle.json --device mpu6050 --seed 2 --out c2.csv

# The fit, with the lag and without.
check "fit --thermal" "$gyrocal" fit --thermal --log c1.csv --out t.json
check "the fit prints its drift" grep -q "compensated: max - min" last-out.txt
check_json "a cubic with the lag kept" t.json "d['type'] == 'thermal' and d['thermal']['degree'] == 3 and d['fit']['hysteresis']['kept'] and 60 < d['thermal']['lag_s'] < 120"
check_json "standard errors for every coefficient" t.json "all(len(r) == 4 and all(e > 0 for e in r) for r in d['thermal']['standard_errors_dps'])"
check "fit without the lag" "$gyrocal" fit --thermal --log c1.csv --hysteresis off --out t-off.json
check "fit --degree auto" "$gyrocal" fit --thermal --log c1.csv --degree auto --hysteresis off --out t-auto.json
check_json "auto: the held-out error of each degree" t-auto.json "len(d['fit']['degree_heldout']) == 6 and 1 <= d['thermal']['degree'] <= 5"

# On the second seed: the residual drift falls, and falls further with the lag.
check "validate --thermal" "$gyrocal" validate --thermal --model t.json --log c2.csv --json check.json --plot bias.png
check_json "the drift falls 20 times on x" check.json "d['raw_drift_peak_to_peak_dps'][0] > 20 * d['residual_drift_peak_to_peak_dps'][0]"
check "validate without the lag" "$gyrocal" validate --thermal --model t-off.json --log c2.csv --json check-off.json
check "the lag pays off on x" python3 -c "
import json
a, b = json.load(open('check.json')), json.load(open('check-off.json'))
assert 2 * a['residual_drift_rms_dps'][0] < b['residual_drift_rms_dps'][0], (a, b)"
check "the plot's data" test -s bias.dat -a -s bias-model.dat

# Compensation with the temp column, streamed.
check "compensate" "$gyrocal" compensate --model t.json --in c2.csv --out c2-comp.csv
check_csv "compensated: the bias is gone" c2-comp.csv "abs(sum(r['gx'] for r in rows) / len(rows)) < 0.02 and len(rows) == 480000"

# Real logs: PX4's sensor_gyro carries the gyro's temperature (about 40 C in these),
# which the model takes row by row: compensated = raw - p(T).
for f in "$logs/ulog/pyulog__sample_log_small.ulg"; do
  name=$(basename "$f")
  check "compensate $name" "$gyrocal" compensate --model t-off.json --in "$f" --out "$name.csv"
  check "convert $name" "$gyrocal" convert --log "$f" --out "$name-raw.csv"
  check "$name: the bias at each row's temperature removed" python3 -c "
import csv, json, sys
m = json.load(open('t-off.json'))['thermal']
rows = lambda p: list(csv.DictReader(l for l in open(p) if not l.startswith('#')))
comp, raw = rows('$name.csv'), rows('$name-raw.csv')
assert len(comp) == len(raw) > 5
for c, r in zip(comp, raw):
    x = min(max(float(r['temp']), m['tmin_c']), m['tmax_c']) - m['tref_c']
    for i, g in enumerate(('gx', 'gy', 'gz')):
        p = sum(k * x ** j for j, k in enumerate(m['coefficients_dps'][i]))
        assert abs(float(c[g]) - (float(r[g]) - p)) < 2e-6, (g, c[g], r[g], p)"
done

# sensor_combined carries no temperature: a thermal model refuses it.
expect_fail "a ULog stream without temperature" 1 "no temp column" "$gyrocal" compensate --model t-off.json --in "$logs/ulog/pyulog__sample_appended_multiple.ulg" --topic sensor_combined --out x.csv

# In front of a rate-table model: its bias replaced by the curve.
check "a rate plan" "$gyrocal" plan --max-dps 30 --hold-s 10 --out rp.json
check "a rate-table session" "$gyrocal" simulate --plan rp.json --device mpu6050 --out cal.csv
check "a rate-table model" "$gyrocal" fit --log cal.csv --out linear.json
check "fit --thermal --base" "$gyrocal" fit --thermal --log c1.csv --base linear.json --out tb.json
check_json "the base is kept" tb.json "d['base']['type'] == 'linear' and len(d['thermal']['zero_dps']) == 3"
check "compensate with the base" "$gyrocal" compensate --model tb.json --in c2.csv --out c2-base.csv

# Rate-table runs at several soaks: K(T) and b(T).
check "plan soaks" "$gyrocal" plan --series R5 --max-dps 40 --hold-s 20 --temperatures 0,30,60 --soak-min 30 --out soaks.json
check_json "the soaks' schedule" soaks.json "[p['temp_c'] for p in d['ambient']] == [0, 0, 30, 30, 60]"
check "simulate the soaks" "$gyrocal" simulate --plan soaks.json --device mpu6050 --out soaks.csv
check "simulate them again" "$gyrocal" simulate --plan soaks.json --device mpu6050 --seed 2 --out soaks2.csv
check "fit --thermal --soaks" "$gyrocal" fit --thermal --soaks --log soaks.csv --out k.json
check_json "the scale tempcos within 50 ppm/C" k.json "all(abs(1e6 * d['thermal']['scale_coefficients'][4 * i][1] / d['thermal']['scale_coefficients'][4 * i][0] - t) < 50 for i, t in enumerate((50, -40, 30)))"
check "a plain fit of the soaks" "$gyrocal" fit --log soaks.csv --out k-plain.json
check "validate both on the second seed" "$gyrocal" validate --model k.json --model k-plain.json --log soaks2.csv --json k-results.json
check "K(T) beats one K on every band" python3 -c "
import json
r = json.load(open('k-results.json'))
err = lambda m: sum(x['abs_error_dps'] for x in r if x['model'] == m) / sum(1 for x in r if x['model'] == m)
assert 5 * err('k') < err('k-plain'), (err('k'), err('k-plain'))"
expect_fail "one soak is no K(T)" 1 "one soak" "$gyrocal" fit --thermal --soaks --log cal.csv --out x.json
check "K(T) to C" "$gyrocal" export --model k.json --out k.h
check "K(T) to C in q31" "$gyrocal" export --model k.json --numeric q31 --lsb-per-dps 131 --out kq.h
check "K(T)'s solve in the header" grep -q "gyrocal_thermal_scale_coef" k.h
check "K(T)'s chord method in the q31 header" grep -q "gyrocal_q_thermal_scale(&gyrocal_thermal" kq.h
expect_fail "q31 K(T) beyond 2047 deg/s" 1 "2047 deg/s" "$gyrocal" export --model k.json --numeric q31 --lsb-per-dps 8.2 --out x.h
check "K(T) to PX4: the bias curve, K(T) said" "$gyrocal" export --model k.json --format px4 --device-id 7 --allow-partial --out k.params
check "the cost of K(T) on stderr" grep -q "K(T)" last-err.txt

# The flight stacks.
check "export px4" "$gyrocal" export --model t.json --format px4 --device-id 2293768 --out t.params
check "px4: TC_G0 and no CAL offset" python3 -c "
rows = [l.split('\t') for l in open('t.params') if not l.startswith('#')]
p = {r[2]: (float(r[3]), r[4].strip()) for r in rows}
assert p['TC_G_ENABLE'] == (1, '6') and p['TC_G0_ID'] == (2293768, '6') and p['CAL_GYRO0_XOFF'][0] == 0
assert all('TC_G0_X%d_%d' % (k, i) in p for k in range(4) for i in range(3))"
check "px4: the lag is reported" grep -q "lag (hysteresis)" last-err.txt
check "export ardupilot" "$gyrocal" export --model t.json --format ardupilot --out t.parm
check "ardupilot: INS_TCAL1" python3 -c "
p = dict(l.strip().split(',') for l in open('t.parm') if not l.startswith('#'))
assert p['INS_TCAL1_ENABLE'] == '1' and 'INS_GYR1_CALTEMP' in p and 'INS_TCAL1_GYR3_Z' in p"
expect_fail "px4 needs the device id" 2 "--device-id" "$gyrocal" export --model t.json --format px4 --out x.params
check "nothing written" test ! -e x.params

# A serial capture: temperature first, no header, no time, counts.
awk -F, 'NR > 2 && NR < 200000 {printf "%d,%d,%d,%d\n", ($8 - 36.53) * 340, $2 * 131, $3 * 131, $4 * 131}' c1.csv > serial.csv
check "fit a capture" "$gyrocal" fit --thermal --log serial.csv --columns temp,gx,gy,gz --rate-hz 100 --lsb-per-dps 131 --temp-lsb-per-c 340 --temp-offset-c 36.53 --hysteresis off --min-span-c 5 --out ts.json
check_json "the capture's range in deg C" ts.json "-10 < d['thermal']['tmin_c'] < 0 and d['fit']['samples'] == 199997"
expect_fail "a capture without --columns" 1 "--columns" "$gyrocal" fit --thermal --log serial.csv --out x.json
expect_fail "--columns on a file with a header" 1 "header row of its own" "$gyrocal" fit --thermal --log c1.csv --columns t,gx,gy,gz,wx,wy,wz,temp --out x.json

# The refusals.
expect_fail "no temp column" 1 "no temp column" "$gyrocal" fit --thermal --log "$real/static_tinit_449s.csv" --out x.json
expect_fail "a span too narrow" 1 "--min-span-c" "$gyrocal" fit --thermal --log c1.csv --end-s 500 --out x.json
expect_fail "a rate-table log" 1 "static session" "$gyrocal" fit --thermal --log cal.csv --out x.json
expect_fail "compensate without temp" 1 "no temp column" "$gyrocal" compensate --model t.json --in "$real/static_tinit_449s.csv" --out x.csv
check "plateau validation at each plateau's temperature" "$gyrocal" validate --model t.json --model linear.json --log cal.csv
expect_fail "validate --thermal of a plain model" 2 "no thermal part" "$gyrocal" validate --thermal --model linear.json --log c2.csv
expect_fail "bad degree" 2 "--degree" "$gyrocal" fit --thermal --log c1.csv --degree 9 --out x.json
expect_fail "bad hysteresis" 2 "hysteresis" "$gyrocal" fit --thermal --log c1.csv --hysteresis maybe --out x.json
expect_fail "a base with a thermal part" 2 "thermal part already" "$gyrocal" fit --thermal --log c1.csv --base t.json --out x.json
expect_fail "plan: no sweep" 2 "1 deg C apart" "$gyrocal" plan --thermal --from-c 20 --to-c 20 --out x.json
expect_fail "plan: --thermal with rates" 2 "no rates" "$gyrocal" plan --thermal --max-dps 10 --out x.json
check "no output of any refusal" test ! -e x.json -a ! -e x.csv

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
