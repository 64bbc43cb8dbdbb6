#!/usr/bin/env bash
# End-to-end test of the gyrocal program on real files: every verb, the exit statuses, the error
# messages, and that a failed run leaves no output and never changes its inputs.
set -u
harness="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/harness.sh"
gyrocal="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"

# The paper's plan and a validation plan.
check "plan R5" "$gyrocal" plan --series R5 --max-dps 75 --hold-s 20 --out plan.json
check_json "plan has 23 points per frame" plan.json "all(sum(s['frame'] == f for s in d['steps']) == 23 for f in ('outer', 'middle', 'inner'))"
check_json "plan has 69 steps of 20 s" plan.json "len(d['steps']) == 69 and all(s['hold_s'] == 20 for s in d['steps'])"
check "plan prints the rates" grep -q "rates (deg/s) per frame: 0 1 -1 1.6 -1.6 2.5 -2.5 4 -4 6.3 -6.3 10 -10 16 -16 25 -25 40 -40 63 -63 75 -75" last-out.txt
check "validation plan" "$gyrocal" plan --rates -1,2,-3,30,-50,70 --hold-s 30 --frames outer --out vplan.json
check_json "validation plan steps" vplan.json "[(s['frame'], s['rate_dps']) for s in d['steps']] == [('outer', r) for r in (-1, 2, -3, 30, -50, 70)]"

# Simulate, twice with one seed: the same bytes.
check "simulate" "$gyrocal" simulate --plan plan.json --device mpu6050 --seed 5 --out cal.csv
check "simulate again" "$gyrocal" simulate --plan plan.json --device mpu6050 --seed 5 --out cal2.csv
check "same seed, same bytes" cmp cal.csv cal2.csv
check "simulate validation" "$gyrocal" simulate --plan vplan.json --device mpu6050 --seed 6 --out val.csv

# Segment with and without the true-rate columns.
check "segment" "$gyrocal" segment --log cal.csv --out means.csv
check "69 plateaus" test "$(grep -c '^[xyz],' means.csv)" -eq 69
cut -d, -f1-4 cal.csv > blind.csv
check "segment by plan timing" "$gyrocal" segment --log blind.csv --plan plan.json --out means-blind.csv
check "69 plateaus by plan timing" test "$(grep -c '^[xyz],' means-blind.csv)" -eq 69
check "alignment reported" grep -q "plan aligned" last-out.txt

# Fit, validate, compensate.
check "fit" "$gyrocal" fit --means means.csv --model linear --out linear.json
check "fit prints K and the condition number" grep -q "condition number" last-out.txt
check "fit from a log" "$gyrocal" fit --log blind.csv --plan plan.json --model linear --out linear2.json
check "validate" "$gyrocal" validate --model linear.json --model linear2.json --log val.csv --json results.json
check "validate prints Table 4" grep -q "Table 4: absolute error" last-out.txt
check_json "results have 12 records" results.json "len(d) == 12 and all(len(r['raw_dps']) == len(r['compensated_dps']) == 3 for r in d)"
check_json "results of both models, each rate once" results.json "sorted((r['model'], r['rate_dps']) for r in d) == sorted((m, r) for m in ('linear', 'linear2') for r in (-1, 2, -3, 30, -50, 70))"
check_json "abs_error_dps is the error of the compensated axis" results.json "all(math.isclose(r['abs_error_dps'], abs(r['compensated_dps']['xyz'.index(r['axis'])] - r['rate_dps'])) for r in d)"
check "compensate" "$gyrocal" compensate --model linear.json --in val.csv --out comp.csv
check "compensated log keeps the rows" test "$(wc -l < comp.csv)" -eq "$(($(wc -l < val.csv) - 1))"
check "compensated log keeps the columns" test "$(head -1 comp.csv)" = "t,gx,gy,gz,wx,wy,wz,temp"
# At +70 deg/s the compensated x is within 0.1 deg/s of the table.
check_csv "compensation is right" comp.csv "abs(sum(r['gx'] for r in rows if r['wx'] == 70) / sum(r['wx'] == 70 for r in rows) - 70) < 0.1"

# The neural network: fit on means and on raw samples, plots, validate and compensate.
check "fit nn" "$gyrocal" fit --means means.csv --model nn --restarts 2 --out nn.json
check "nn summary" grep -q "neural network 3-5-3" last-out.txt
check "regression plot" test -s nn-regression.png -a -s nn-regression.dat
check "performance plot" test -s nn-performance.png -a -s nn-performance.dat
expect_fail "no gnuplot: a clear note, the data kept" 0 "gnuplot is not installed" env PATH=/nonexistent "$gyrocal" fit --means means.csv --model nn --out nogp.json
check "no gnuplot: plot data written" test -s nogp-regression.dat -a -s nogp-plots.gp -a ! -e nogp-regression.png
check "fit nn on raw samples" "$gyrocal" fit --log cal.csv --model nn --samples raw --decimate 10 --divide plateau --hidden 4 --trainer lm --epochs 30 --out nn-raw.json --no-plots
check "no plots when asked" test ! -e nn-raw-regression.png
check "validate both" "$gyrocal" validate --model linear.json --model nn.json --log val.csv --json both.json
check "band summary" grep -q "linear / nn: low band" last-out.txt
check_json "results for both models" both.json "sum(r['model'] == 'nn' for r in d) == 6 and sum(r['model'] == 'linear' for r in d) == 6"
check "compensate with nn" "$gyrocal" compensate --model nn.json --in val.csv --out comp-nn.csv
check_csv "nn compensation is right" comp-nn.csv "abs(sum(r['gx'] for r in rows if r['wx'] == 70) / sum(r['wx'] == 70 for r in rows) - 70) < 0.2"
expect_fail "zero hidden units" 2 "1 to 1000 units" "$gyrocal" fit --means means.csv --model nn --hidden 0 --out z.json
expect_fail "raw samples need a log" 2 "needs the log" "$gyrocal" fit --means means.csv --model nn --samples raw --out z.json
expect_fail "network flags on linear" 2 "apply to --model nn only" "$gyrocal" fit --means means.csv --model linear --hidden 5 --out z.json
expect_fail "unknown trainer" 2 "lm, gd or gdx" "$gyrocal" fit --means means.csv --model nn --trainer adam --out z.json
check "no model after bad settings" test ! -e z.json

# The linear model's variants.
check "fit linear-asym" "$gyrocal" fit --means means.csv --model linear-asym --out asym.json
check "fit poly" "$gyrocal" fit --means means.csv --model poly --degree 5 --out poly.json
check "poly degree 5" grep -q "degree 5" last-out.txt
check "fit table" "$gyrocal" fit --means means.csv --model table --out table.json
check "validate variants" "$gyrocal" validate --model linear.json --model asym.json --model poly.json --model table.json --log val.csv
check "compensate with table" "$gyrocal" compensate --model table.json --in val.csv --out comp-table.csv
# The paper's device is blind below its threshold: the table model flags those samples.
check "simulate blind device" "$gyrocal" simulate --plan plan.json --device paper --seed 3 --out pcal.csv
check "segment blind device" "$gyrocal" segment --log pcal.csv --out pmeans.csv
check "fit table with a blind zone" "$gyrocal" fit --means pmeans.csv --model table --out ptable.json
check "table reports the blind zone" grep -q "blind from" last-out.txt
check "compensate flags blind samples" "$gyrocal" compensate --model ptable.json --in pcal.csv --out pcomp.csv
check "blind columns" grep -q "^t,gx,gy,gz,wx,wy,wz,temp,blind_x,blind_y,blind_z$" pcomp.csv
check_csv "blind samples flagged at 1 deg/s, rate 0" pcomp.csv "sum(r['wx'] == 1 and r['blind_x'] == 1 and r['gx'] == 0 for r in rows) > 100"
check_csv "no flags at 40 deg/s" pcomp.csv "not any(r['wx'] == 40 and r['blind_x'] == 1 for r in rows)"

# Cross-validation ranks the models.
check "compare" "$gyrocal" compare --means means.csv --models linear,poly,table,nn --restarts 2 --json cmp.json --validation-log val.csv
check "compare ranks per band" grep -q "low high model" last-out.txt
check_json "compare json ranks" cmp.json "sorted(r['high_band_rank'] for r in d if r.get('summary')) == [1, 2, 3, 4]"
check "compare sensed only" "$gyrocal" compare --means means.csv --models linear,table --sensed-only --bootstrap 100
check "compare sensed only says so" grep -q "Sensed rates only: the plateaus below the threshold" last-out.txt
check "compare per rate" grep -q "at each held-out rate magnitude" last-out.txt
check_json "compare json summaries" cmp.json "sorted(r['model'] for r in d if r.get('summary')) == ['linear', 'nn', 'poly', 'table']"
check_json "compare json validation" cmp.json "all(r['validation_high_band_dps'] > 0 for r in d if r.get('summary'))"
expect_fail "compare unknown model" 2 "unknown model 'lin'" "$gyrocal" compare --means means.csv --models lin
expect_fail "compare no means" 1 "nope.csv" "$gyrocal" compare --means nope.csv
# Figures of merit, with the threshold and resolution tests in the plan.
check "plan with tests" "$gyrocal" plan --series R10 --max-dps 100 --min-dps 1 --threshold-test --threshold-min-dps 0.1 --resolution-test 10 --resolution-max-step-dps 0.1 --zero-hold-s 250 --hold-s 10 --rest-s 1 --frames outer --out tplan.json
check "plan lists the threshold test" grep -q "rates (deg/s) per frame: 0 0.1 -0.1 0 0.125 -0.125 0" last-out.txt
check "plan lists the resolution test" grep -q " 10 10.001 10 10.0013 10 " last-out.txt
check "simulate the tests" "$gyrocal" simulate --plan tplan.json --device paper --seed 2 --out tlog.csv
check "segment the tests" "$gyrocal" segment --log tlog.csv --plan tplan.json --out tmeans.csv
check "metrics" "$gyrocal" metrics --means tmeans.csv --log tlog.csv --json metrics.json
check_json "metrics threshold of the paper device" metrics.json "d['x']['threshold_dps'] == 2.5"
check "metrics blind zone reported" grep -q "x axis does not sense" last-out.txt
check_json "metrics resolution" metrics.json "d['x']['resolution_steps'] == 21 and d['x']['resolution_base_dps'] == 10"
check "metrics 100 s stability" grep -q "bias stability, 100 s (deg/h) *[0-9]" last-out.txt
expect_fail "metrics bad criterion" 2 "--criterion" "$gyrocal" metrics --means tmeans.csv --criterion 2
expect_fail "threshold test with a list" 2 "extend series plans" "$gyrocal" plan --rates 1,2 --threshold-test --out z.json
# Noise analysis of a static log.
check "simulate static" "$gyrocal" simulate --static --hours 0.5 --device mpu6050 --seed 4 --out static.csv
check "static log length" test "$(grep -vc '^#' static.csv)" -eq 180001
check "allan" "$gyrocal" allan --log static.csv --json allan.json --plot allan.png --modified
check_json "allan json per axis" allan.json "sorted(d) == ['gx', 'gy', 'gz']"
check_json "allan json curves" allan.json "all(len(d[a]['mdev']) == len(d[a]['modified_tau_s']) > 5 for a in d)"
check_json "allan json noise density" allan.json "all(0.004 <= d[a]['noise_density_dps_rthz'] < 0.006 for a in d)"
check "allan plot" test -s allan.png
check "allan names the units" grep -q "deg/s/sqrt(Hz)" last-out.txt
awk -F, 'BEGIN {srand(3)} /^#/ {next} $1 == "t" {print $0 ",ax,ay,az"; next} {print $0 "," (0.01 * sin($1) + 0.004 * (rand() - 0.5)) "," (0.004 * (rand() - 0.5) - 0.02) "," (9.81 + 0.004 * (rand() - 0.5))}' static.csv > imu-static.csv
expect_fail "allan: the noise file needs the accelerometer too" 1 "no ax,ay,az" "$gyrocal" allan --log static.csv --kalibr imu.yaml
expect_fail "allan --strict noise file needs the random walk" 1 "too short" "$gyrocal" allan --log imu-static.csv --kalibr imu.yaml --json allan2.json --strict
check "no files after a refused noise file" test ! -e imu.yaml -a ! -e allan2.json
check "allan noise file with a bound on the random walk" "$gyrocal" allan --log imu-static.csv --kalibr imu.yaml --json allan2.json
check "the bound is warned of" grep -q "upper bound" last-err.txt
check "the bound is marked in the file" grep -q "upper bound" imu.yaml
check "a CSV log's noise file says its topic is a placeholder" grep -q "rostopic: /imu0   # a placeholder" imu.yaml
check "allan with accelerometer" "$gyrocal" allan --log imu-static.csv --taus decade --json allan-imu.json
check_json "accelerometer in m/s^2" allan-imu.json "[d[a]['unit'] for a in ('ax', 'ay', 'az')] == ['m/s^2'] * 3 and d['gx']['unit'] == 'deg/s'"
check_json "accelerometer keys" allan-imu.json "all(d[a]['noise_density_mps2_rthz'] > 0 for a in ('ax', 'ay', 'az'))"
check "accelerometer in the table" grep -q "velocity random walk" last-out.txt
check "stats of the static log" "$gyrocal" stats --log static.csv --json stats.json
check "stats gives the bias and its unit" grep -qE "^gx +-?[0-9.]+ .*deg/s$" last-out.txt
check_json "stats json" stats.json "d['format'] == 'gyrocal.stats/1' and d['rows'] == 180000 and 'mean_dps' in d['channels']['gx']"
expect_fail "allan bad taus" 2 "--taus" "$gyrocal" allan --log static.csv --taus weekly
awk -F, '/^#/ {next} NR < 2003 && NR != 1003' static.csv > gap.csv
check "allan splits a log at its gap" "$gyrocal" allan --log gap.csv
check "and pools the stretches" grep -q "1999 samples in 2 unbroken stretches" last-out.txt
check "allan takes the longest stretch" "$gyrocal" allan --log gap.csv --gaps longest
check "and says so" grep -q "1000 samples of 1999 read: the longest unbroken stretch" last-out.txt
head -40 static.csv > short.csv
expect_fail "allan refuses a log too short" 1 "needs 64 or more" "$gyrocal" allan --log short.csv --kalibr imu2.yaml
check "and writes no noise file" test ! -e imu2.yaml
expect_fail "static needs hours" 2 "--hours" "$gyrocal" simulate --static --out z.csv
expect_fail "static with a plan" 2 "excludes" "$gyrocal" simulate --static --hours 1 --plan plan.json --out z.csv
expect_fail "degree on linear" 2 "--degree applies to --model poly (and --thermal) only" "$gyrocal" fit --means means.csv --model linear --degree 3 --out z.json
expect_fail "even degree" 2 "odd degree" "$gyrocal" fit --means means.csv --model poly --degree 4 --out z.json

# The paper recomputed from its own tables.
check "reproduce" "$gyrocal" reproduce --out repro --seeds 20
check "reproduce finds the misprint" grep -q "raw sign is a misprint" last-out.txt
check "reproduce report" grep -q "What the numbers do and do not support" repro/REPORT.md
check "reproduce plots" test -s repro/reproduce-table1.png -a -s repro/reproduce-errors.png
expect_fail "reproduce bad seeds" 2 "--seeds must be from 1 to 10000" "$gyrocal" reproduce --seeds 0

# Bad usage: exit 2.
expect_fail "unknown series" 2 "R7" "$gyrocal" plan --series R7 --max-dps 75 --out p.json
expect_fail "unknown flag" 2 "--bogus" "$gyrocal" plan --bogus --out p.json
expect_fail "missing required flag" 2 "--out" "$gyrocal" plan --series R5 --max-dps 75
expect_fail "unknown model" 2 "unknown model 'cubic'" "$gyrocal" fit --means means.csv --model cubic --out m.json
check "no file for bad usage" test ! -e p.json -a ! -e m.json

# Bad data: exit 1 with file and line; no output; inputs unchanged.
expect_fail "missing file" 1 "nothere.csv: cannot open" "$gyrocal" segment --log nothere.csv --out m.csv
printf 't,gx,gy,gz\n0,1,2,3\n0.01,1,oops,3\n' > bad.csv
expect_fail "text in a number" 1 "bad.csv:3: column 'gy': expected a number, found 'oops'" "$gyrocal" compensate --model linear.json --in bad.csv --out c.csv
printf 't,gx,gy,gz\n0,1,2,3\n0.01,1,2\n' > trunc.csv
expect_fail "truncated line" 1 "trunc.csv:3: expected 4 fields" "$gyrocal" segment --log trunc.csv --plan plan.json --out m.csv
printf 't,gx,gz\n0,1,3\n' > nocol.csv
expect_fail "missing column" 1 "nocol.csv:1: header: missing column(s) gy" "$gyrocal" segment --log nocol.csv --plan plan.json --out m.csv
printf 't,gx,gy,gz\n0,1,2,3\n0.02,1,2,3\n0.01,1,2,3\n' > back.csv
expect_fail "time goes back" 1 "back.csv:4: time goes back" "$gyrocal" compensate --model linear.json --in back.csv --out c.csv
printf 't,gx,gy,gz\n0,1,2,3\n0.01,NaN,2,3\n' > nan.csv
expect_fail "NaN" 1 "nan.csv:3: column 'gx': expected a finite number" "$gyrocal" compensate --model linear.json --in nan.csv --out c.csv
check "no half-written output" test ! -e c.csv -a ! -e m.csv
echo "precious" > keep.csv
cp val.csv val-copy.csv
printf '{"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0,0,0], "K": [[1,0,0],[0,1,0]]}' > wrong.json
expect_fail "model with wrong dimensions" 1 "wrong.json: K: expected 3 rows of 3 numbers" "$gyrocal" compensate --model wrong.json --in val.csv --out keep.csv
check "existing output left alone" test "$(cat keep.csv)" = "precious"
# A log that fails half-way leaves no output either: a good head, then a bad row.
{ cat val.csv; echo "99999,1,x,3,0,0,0,25"; } > late.csv
expect_fail "late error" 1 "late.csv:$(($(wc -l < val.csv) + 1)):" "$gyrocal" compensate --model linear.json --in late.csv --out late-out.csv
check "no output after a late error" test ! -e late-out.csv
check "input unchanged" cmp val.csv val-copy.csv
expect_fail "one frame only" 1 "cannot determine K" "$gyrocal" fit --log val.csv --model linear --out one.json
expect_fail "output over input" 2 "inputs are never overwritten" "$gyrocal" compensate --model linear.json --in val.csv --out val.csv
check "help on a verb" "$gyrocal" simulate --help
check "help names units" grep -q "deg/s" last-out.txt
# Saturation is a warning, not an error.
check "saturating plan" "$gyrocal" plan --rates 100,300 --hold-s 20 --out sat.json
check "simulate saturating plan" "$gyrocal" simulate --plan sat.json --device mpu6050 --out sat.csv
check "segment saturating log" "$gyrocal" segment --log sat.csv --out sat-means.csv
check "saturation warning" grep -q "warning: plateau 2 (x axis, +300 deg/s.*saturated" last-err.txt

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
