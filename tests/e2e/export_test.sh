#!/usr/bin/env bash
# gyrocal export from the command line: every model type in every numeric form as a C header
# that compiles cleanly as C99 under gcc and clang and as C++ under g++ and clang++, whose
# self-test passes on this host; the PX4 and ArduPilot parameter files; and the refusals.
#   tests/e2e/export_test.sh GYROCAL WORK_DIR
set -uo pipefail
gyrocal=$1
work=$2
rm -rf "$work"
mkdir -p "$work"
cd "$work" || exit 1
failures=0
checks=0
pass() { checks=$((checks + 1)); }
fail() {
  checks=$((checks + 1))
  failures=$((failures + 1))
  echo "FAIL: $*"
}

"$gyrocal" demo --out demo > /dev/null || { echo "demo failed"; exit 1; }
cp demo/linear.json demo/nn.json .
for type in linear-asym poly table; do "$gyrocal" fit --means demo/means.csv --model "$type" --out "$type.json" > /dev/null; done

cat > selftest.c << 'C'
#include HEADER
#include <stdio.h>
int main(void) {
  const int failures = gyrocal_self_test();
  printf("%d\n", failures);
  return failures != 0;
}
C
strict=(-Wall -Wextra -Werror -pedantic -Wconversion -Wdouble-promotion -Wshadow -Wcast-qual -Wstrict-aliasing)
# compiles HEADER strictly with each compiler given and runs its self-test: one check per compiler
compile_and_self_test() {
  local header=$1 what=$2; shift 2
  local cc
  for cc in "$@"; do
    # shellcheck disable=SC2086
    if $cc "${strict[@]}" -DHEADER="\"$header\"" selftest.c -o selftest 2> cc.txt && [[ $(./selftest) == 0 ]]; then
      pass
    else
      fail "$what: $cc"
      head -5 cc.txt
    fi
  done
}
for model in linear linear-asym poly table nn; do
  for numeric in f32 f64 q31; do
    header="$model-$numeric.h"
    if ! "$gyrocal" export --model "$model.json" --numeric "$numeric" --lsb-per-dps 131 --out "$header" > "$header.txt"; then
      fail "export $model $numeric"
      continue
    fi
    pass
    compile_and_self_test "$header" "$model $numeric" "gcc -std=c99" "clang -std=c99" "g++ -x c++ -std=c++17" \
      "clang++ -x c++ -std=c++20"
    # nothing from the C library but stdint.h
    if grep '#include' "$header" | grep -qv '<stdint.h>'; then fail "$header includes more than <stdint.h>"; else pass; fi
    if grep -Eq 'malloc|free\(|alloca' "$header"; then fail "$header allocates"; else pass; fi
  done
done

# A thermal model in front of each model type, alone, and with a scale part (K(T) from rate-table
# runs at three soaks): gyrocal_compensate_t (compensate_t_q in q31), its lag and its thermal golden
# vectors, in every numeric form.
"$gyrocal" plan --thermal --cycle --from-c 0 --to-c 40 --ramp-c-per-min 4 --soak-min 2 --warmup-s 0 --out thermal-plan.json > /dev/null
"$gyrocal" simulate --plan thermal-plan.json --device mpu6050 --sample-rate-hz 10 --out thermal-session.csv > /dev/null
"$gyrocal" fit --thermal --log thermal-session.csv --base linear.json --hysteresis lag --out thermal.json > /dev/null
"$gyrocal" fit --thermal --log thermal-session.csv --hysteresis off --out thermal-alone.json > /dev/null
"$gyrocal" plan --series R5 --max-dps 40 --hold-s 20 --temperatures 0,30,60 --soak-min 30 --out soaks.json > /dev/null
"$gyrocal" simulate --plan soaks.json --device mpu6050 --out soaks.csv > /dev/null
"$gyrocal" fit --thermal --soaks --log soaks.csv --out thermal-scale.json > /dev/null 2>&1
thermal_models=(thermal thermal-alone thermal-scale)
for base in linear-asym poly table nn; do
  "$gyrocal" fit --thermal --log thermal-session.csv --base "$base.json" --out "thermal-$base.json" > /dev/null
  thermal_models+=("thermal-$base")
done
for model in "${thermal_models[@]}"; do
  for numeric in f32 f64 q31; do
    header="$model-$numeric.h"
    if "$gyrocal" export --model "$model.json" --numeric "$numeric" --lsb-per-dps 131 --out "$header" > "$header.txt"; then pass; else
      fail "export $model $numeric"; continue; fi
    compile_and_self_test "$header" "$model $numeric" "gcc -std=c99" "clang -std=c99" "g++ -x c++ -std=c++17" \
      "clang++ -x c++ -std=c++20"
    suffix=$([[ $numeric == q31 ]] && echo _q)
    if grep -q "gyrocal_compensate_t$suffix(const" "$header" && grep -q "gyrocal_thermal_lag_update$suffix" "$header"; then pass; else
      fail "$header has no compensate_t$suffix or lag"; fi
  done
done
# The self-test sees a thermal golden rate one step off: 2 LSB in q31, 0.01 deg/s in f32.
for header in thermal-q31.h thermal-scale-f32.h; do
  python3 - "$header" << 'PY'
import re, sys
h = sys.argv[1]
s = open(h).read()
q = 'q31' in h
at = s.index('_thermal_golden_rate' + ('' if q else '_dps') + '[')
m = re.compile(r'INT64_C\((-?\d+)\)' if q else r'(-?\d+\.\d+(?:e[+-]?\d+)?)').search(s, at)
v = str(int(m.group(1)) + 2) if q else repr(float(m.group(1)) + 0.01)
open('bad-' + h, 'w').write(s[:m.start(1)] + v + s[m.end(1):])
PY
  if gcc -std=c99 -DHEADER="\"bad-$header\"" selftest.c -o selftest 2> cc.txt && [[ $(./selftest) == 1 ]]; then pass; else
    fail "the thermal self-test of $header misses a wrong golden rate"; fi
done
# compensate_t through the lag on the host against gyrocal compensate of the same samples, 0.1 s
# apart: the same rates to 2e-5 deg/s (both written to 1e-6)
cat > thermal_host.c << 'C'
#include "thermal-f64.h"
#include <stdio.h>
int main(void) {
  double t, gx, gy, gz, temp, w[3];
  gyrocal_thermal_lag lag;
  int first = 1;
  while (scanf("%lf,%lf,%lf,%lf,%lf", &t, &gx, &gy, &gz, &temp) == 5) {
    const double raw[3] = {gx, gy, gz};
    if (first) gyrocal_thermal_lag_start(&lag, temp, 0.1), first = 0;
    (void)gyrocal_compensate_t(raw, gyrocal_thermal_lag_update(&lag, temp), w);
    printf("%.6f,%.6f,%.6f\n", w[0], w[1], w[2]);
  }
  return 0;
}
C
awk 'BEGIN { print "t,gx,gy,gz,temp"; for (k = 0; k < 3000; ++k) printf "%.1f,%.3f,%.3f,%.3f,%.3f\n", k / 10, 1 + k % 7, -2, 0.5, -5 + k / 50 }' > few.csv
if gcc -std=c99 "${strict[@]}" thermal_host.c -o thermal_host && "$gyrocal" compensate --model thermal.json --in few.csv --out few-comp.csv > /dev/null 2>&1 &&
    tail -n +2 few.csv | ./thermal_host > few-c.csv && tail -n +2 few-comp.csv | cut -d, -f2-4 | paste -d, - few-c.csv |
  awk -F, '{ for (i = 1; i <= 3; ++i) { d = $i - $(i + 3); if (d < 0) d = -d; if (d > m) m = d } } END { exit !(NR == 3000 && m <= 2e-5) }'; then pass; else
  fail "compensate_t of the f64 header is gyrocal compensate's"; fi

# The same in q31: counts and the temperature in 2^-16 deg C through compensate_t_q and the fixed-point
# lag, against gyrocal compensate of the counts / 131: within 2 output LSB (3.1e-5 deg/s).
cat > thermal_host_q.c << 'C'
#include "thermal-q31.h"
#include <math.h>
#include <stdio.h>
int main(void) {
  double t, gx, gy, gz, temp;
  gyrocal_q_thermal_lag lag;
  int first = 1;
  while (scanf("%lf,%lf,%lf,%lf,%lf", &t, &gx, &gy, &gz, &temp) == 5) {
    const int16_t c[3] = {(int16_t)lround(gx * 131), (int16_t)lround(gy * 131), (int16_t)lround(gz * 131)};
    const int32_t tq = (int32_t)lround(temp * 65536);
    int32_t w[3];
    if (first) gyrocal_thermal_lag_start_q(&lag, tq, 100000u), first = 0;
    (void)gyrocal_compensate_t_q(c, gyrocal_thermal_lag_update_q(&lag, tq), w);
    printf("%.8f,%.8f,%.8f\n", w[0] / 65536.0, w[1] / 65536.0, w[2] / 65536.0);
  }
  return 0;
}
C
awk 'BEGIN { print "t,gx,gy,gz,temp"; for (k = 0; k < 3000; ++k) printf "%.1f,%.12f,%.12f,%.12f,%.8f\n", k / 10, (131 + 131 * (k % 7) + k % 5) / 131, -262 / 131, 66 / 131, -5 + k / 64 }' > few-q.csv
if gcc -std=c99 thermal_host_q.c -o thermal_host_q -lm && "$gyrocal" compensate --model thermal.json --in few-q.csv --out few-q-comp.csv > /dev/null 2>&1 &&
    tail -n +2 few-q.csv | ./thermal_host_q > few-q-c.csv && tail -n +2 few-q-comp.csv | cut -d, -f2-4 | paste -d, - few-q-c.csv |
  awk -F, '{ for (i = 1; i <= 3; ++i) { d = $i - $(i + 3); if (d < 0) d = -d; if (d > m) m = d } } END { exit !(NR == 3000 && m <= 3.1e-5) }'; then pass; else
  fail "compensate_t_q of the q31 header is gyrocal compensate's"; fi

# A prefix names everything: two headers in one program.
"$gyrocal" export --model linear.json --prefix gyro_a --out a.h > /dev/null
"$gyrocal" export --model nn.json --prefix gyro_b --out b.h > /dev/null
cat > two.c << 'C'
#include "a.h"
#include "b.h"
int main(void) { return gyro_a_self_test() + gyro_b_self_test(); }
C
if gcc -std=c99 "${strict[@]}" two.c -o two && ./two; then pass; else fail "two prefixes in one program"; fi

# Provenance: the model file's SHA-256 and the version.
sum=$(sha256sum linear.json | cut -d' ' -f1)
if grep -q "SHA-256 of the model file: $sum" linear-f32.h && grep -q "Written by gyrocal" linear-f32.h; then pass; else
  fail "the header names the model's SHA-256"; fi

# PX4 and ArduPilot: offsets in rad/s; the scale and misalignment they cannot hold are listed, and
# exit 1 unless --allow-partial.
if "$gyrocal" export --model linear.json --format px4 --out gyro.params 2> px4.err; then
  fail "px4 export of a model whose scale error exceeds the threshold exits 0"
else pass; fi
[[ -e gyro.params ]] && fail "a refused px4 export wrote its file" || pass
grep -q "scale factors" px4.err && pass || fail "px4 refusal names what is dropped"
if "$gyrocal" export --model linear.json --format px4 --out gyro.params --allow-partial --device "bench MPU-6050" 2> px4.err; then
  pass
else fail "px4 --allow-partial"; fi
bias_x=$(python3 -c "import json,math; print(json.load(open('linear.json'))['bias_dps'][0]*math.pi/180)")
if python3 - "$bias_x" << 'PY'
import sys
rows = [l.split('\t') for l in open('gyro.params') if not l.startswith('#')]
names = {r[2]: (float(r[3]), r[4].strip()) for r in rows}
assert set(names) == {'CAL_GYRO0_XOFF', 'CAL_GYRO0_YOFF', 'CAL_GYRO0_ZOFF'}, names
assert names['CAL_GYRO0_XOFF'][1] == '9'
assert abs(names['CAL_GYRO0_XOFF'][0] - float(sys.argv[1])) < 1e-8
PY
then pass; else fail "px4 file: names, type 9 and the x offset in rad/s"; fi
grep -q "bench MPU-6050" gyro.params && pass || fail "px4 file names the device"
"$gyrocal" export --model linear.json --format ardupilot --out gyro.parm --allow-partial 2> /dev/null
if grep -q '^INS_GYROFFS_X,' gyro.parm && grep -q '^INS_GYROFFS_Y,' gyro.parm && grep -q '^INS_GYROFFS_Z,' gyro.parm; then
  pass
else fail "ardupilot file"; fi
# A model with the identity K: nothing dropped beyond the threshold, exit 0.
python3 -c "
import json; m = json.load(open('linear.json')); m['K'] = [[1,0,0],[0,1,0],[0,0,1]]; m.pop('fit', None)
json.dump(m, open('offsets-only.json', 'w'))"
if "$gyrocal" export --model offsets-only.json --format ardupilot --out ok.parm 2> /dev/null; then pass; else
  fail "an offsets-only model exports to ardupilot with exit 0"; fi

# D28: linear models of gyros reading 5 to 10 % low at +-2000 deg/s (outputs beyond 2048 deg/s, where
# one float step exceeds 2e-4 deg/s): every header written passes its own self-test.
python3 - << 'PY'
import json, random
random.seed(28)
for k in range(20):
    K = [[random.uniform(0.90, 0.95) if r == c else random.uniform(-0.02, 0.02) for c in range(3)] for r in range(3)]
    b = [random.uniform(-2, 2) for _ in range(3)]
    json.dump({"format": "gyrocal.model/1", "type": "linear", "bias_dps": b, "K": K}, open(f"low{k}.json", "w"))
PY
written=0
for k in $(seq 0 19); do
  "$gyrocal" export --model "low$k.json" --out "low$k.h" > /dev/null 2>&1 || continue
  written=$((written + 1))
  if gcc -std=c99 "${strict[@]}" -DHEADER="\"low$k.h\"" selftest.c -o selftest 2> cc.txt && [[ $(./selftest) == 0 ]]; then pass; else
    fail "low$k.h: exported, and its self-test fails on this host"; fi
done
[[ $written -ge 15 ]] && pass || fail "only $written of 20 plausible low-reading gyros exported as f32"

# D42: a prefix with capitals would share its macros with the lower-case one: refused.
"$gyrocal" export --model linear.json --prefix Gyro --out caps.h > /dev/null 2> caps.err && fail "an upper-case prefix exported" || pass
grep -q "lower-case" caps.err && pass || fail "the prefix refusal says why"

# D27: names cannot start a line of a parameter file.
"$gyrocal" export --model offsets-only.json --format ardupilot --device $'imu\nARMING_CHECK,0' --out inj.parm > /dev/null 2>&1
if [[ $(grep -vc '^#' inj.parm) == 3 ]] && ! grep -q '^ARMING' inj.parm; then pass; else fail "--device injected a line"; cat inj.parm; fi

# Refusals: exit 2 for usage, 1 for data; nothing written.
expect() {  # status, description, command...
  local want=$1 what=$2
  shift 2
  "$@" > out.txt 2> err.txt
  local got=$?
  if [[ $got == "$want" ]]; then pass; else
    fail "$what: exit $got, expected $want"
    cat err.txt
  fi
}
expect 2 "q31 without --lsb-per-dps" "$gyrocal" export --model linear.json --numeric q31 --out q.h
expect 2 "a prefix that is no C name" "$gyrocal" export --model linear.json --prefix '1x;' --out q.h
expect 2 "an unknown format" "$gyrocal" export --model linear.json --format betaflight --out q.h
expect 2 "an unknown numeric form" "$gyrocal" export --model linear.json --numeric f16 --out q.h
expect 2 "the model as output" "$gyrocal" export --model linear.json --out linear.json
expect 1 "a log as model" "$gyrocal" export --model demo/calibration.csv --out q.h
[[ -e q.h ]] && fail "a refused export wrote q.h" || pass
cmp -s linear.json demo/linear.json && pass || fail "the model file was changed"

# A hand-held calibration's model: the gyro and the accelerometer part (and the g-sensitivity) in
# every form that carries them, compiled strictly, self-tested; a corrupted coefficient fails it.
"$gyrocal" plan --procedure multi-position --poses 20 --out mp.json > /dev/null
"$gyrocal" simulate --plan mp.json --device mpu6050 --out mp.csv > /dev/null
"$gyrocal" fit --procedure multi-position --log mp.csv --out hand.json > /dev/null 2>&1 || fail "fit hand.json"
"$gyrocal" fit --procedure multi-position --log mp.csv --g-sensitivity --out hand-g.json > /dev/null 2>&1 || fail "fit hand-g.json"
for case in "hand f32" "hand f64" "hand q31" "hand-g f32" "hand-g f64"; do
  read -r model numeric <<< "$case"
  header="$model-$numeric.h"
  if ! "$gyrocal" export --model "$model.json" --numeric "$numeric" --lsb-per-dps 131 --accel-lsb-per-g 16384 --out "$header" > /dev/null; then
    fail "export $model $numeric"
    continue
  fi
  grep -q "_accel_self_test" "$header" && pass || fail "$header has no accelerometer part"
  compile_and_self_test "$header" "$model $numeric" "gcc -std=c99" "clang -std=c99" "g++ -x c++ -std=c++17"
done
sed 's/gyrocal_g_sensitivity\[9\] = {/&0.01f + /' hand-g-f32.h > corrupt.h
gcc -std=c99 -DHEADER='"corrupt.h"' selftest.c -o selftest && [[ $(./selftest) != 0 ]] && pass || fail "a corrupted G passes the self-test"
# The accelerometer part to the flight stacks: offsets (m/s^2) and scales, within the default check.
for stack in px4 ardupilot; do
  if "$gyrocal" export --model hand.json --format "$stack" --out "hand.$stack" > /dev/null 2> hand.err; then pass; else
    fail "a hand-held model of the mpu6050 to $stack"; cat hand.err; fi
done
if python3 - << 'PY'
import json
m = json.load(open('hand.json'))
rows = {l.split('\t')[2]: float(l.split('\t')[3]) for l in open('hand.px4') if not l.startswith('#')}
ap = dict((l.split(',')[0], float(l.split(',')[1])) for l in open('hand.ardupilot') if not l.startswith('#'))
for i, a in enumerate('XYZ'):
    assert abs(rows[f'CAL_ACC0_{a}OFF'] - m['accel']['bias_mps2'][i]) < 1e-6, a
    assert abs(rows[f'CAL_ACC0_{a}SCALE'] - 1 / m['accel']['K'][i][i]) < 1e-6, a
    assert abs(ap[f'INS_ACCSCAL_{a}'] - rows[f'CAL_ACC0_{a}SCALE']) < 1e-7, a
    assert abs(ap[f'INS_ACCOFFS_{a}'] - rows[f'CAL_ACC0_{a}OFF']) < 1e-7, a
assert len(rows) == 9 and len(ap) == 9
PY
then pass; else fail "the accelerometer's parameters: b_a and 1 / K_a(i, i)"; fi
expect 2 "q31 with the g-sensitivity" "$gyrocal" export --model hand-g.json --numeric q31 --lsb-per-dps 131 --accel-lsb-per-g 16384 --out q.h
expect 2 "q31 accelerometer without its counts" "$gyrocal" export --model hand.json --numeric q31 --lsb-per-dps 131 --out q.h

echo "export: $checks checks, $failures failed"
[[ $failures == 0 ]]
