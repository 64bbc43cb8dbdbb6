#!/usr/bin/env bash
# The temperature goals, measured (docs/thermal-calibration.md, "What it achieves"): on the
# simulated MPU-6050 chamber cycle, -10 to +60 C and back at 1 C/min with 30 min soaks, fitted on
# seed 1 and judged on seed 2, the residual bias drift (max - min and RMS of 10 s means, per axis):
# raw, a cubic fitted PX4's way (every second alike, no lag), gyrocal without the lag, gyrocal's
# default (the lag kept when it pays); and the device's own drift floor: the same length at one
# temperature. Then PX4's 1 C update steps on the held-out ramp, and a day's fit timed.
#   bench/thermal_goals.sh BUILD [WORK]
set -euo pipefail
g="$(cd "$1" && pwd)/gyrocal"
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
work=${2:-$(mktemp -d)}
mkdir -p "$work"
cd "$work"
"$g" plan --thermal --cycle --from-c -10 --to-c 60 --ramp-c-per-min 1 --soak-min 30 --out cycle.json >/dev/null
for s in 1 2; do "$g" simulate --plan cycle.json --device mpu6050 --seed "$s" --out "c$s.csv" >/dev/null; done
"$g" fit --thermal --log c1.csv --hysteresis off --weights time --out px4.json >/dev/null
"$g" fit --thermal --log c1.csv --hysteresis off --out off.json >/dev/null
"$g" fit --thermal --log c1.csv --out default.json >/dev/null
python3 - "$g" <<'PY'
import json, subprocess, sys
g = sys.argv[1]
rows = []
for name, model in (("PX4-style cubic (time-weighted, no lag)", "px4.json"), ("gyrocal --hysteresis off", "off.json"),
                    ("gyrocal default (lag kept)", "default.json")):
    subprocess.run([g, "validate", "--thermal", "--model", model, "--log", "c2.csv", "--json", model + ".check"],
                   check=True, capture_output=True)
    rows.append((name, json.load(open(model + ".check"))))
raw = rows[0][1]
fmt = lambda v: ", ".join("%.4f" % x for x in v)
print("| on seed 2 (held out) | max - min x, y, z (deg/s) | RMS x, y, z (deg/s) | reduction of max - min |")
print("|---|---|---|---|")
print("| raw | %s | %s | 1 |" % (fmt(raw["raw_drift_peak_to_peak_dps"]), fmt(raw["raw_drift_rms_dps"])))
for name, d in rows:
    red = [r / c for r, c in zip(raw["raw_drift_peak_to_peak_dps"], d["residual_drift_peak_to_peak_dps"])]
    print("| %s | %s | %s | %s |" % (name, fmt(d["residual_drift_peak_to_peak_dps"]), fmt(d["residual_drift_rms_dps"]),
                                    ", ".join("%.1f" % x for x in red)))
lag = json.load(open("default.json"))
print("\nlag found: %.1f s (the profile's MEMS lag: 90 s); degree %d" % (lag["thermal"]["lag_s"], lag["thermal"]["degree"]))
PY
# The floor: the same device and length at one temperature (no rise, no chamber), read through a
# thermal model that removes nothing.
python3 - "$src/data/devices/mpu6050.json" <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
d["name"] = "mpu6050-one-temperature"
d["gyro"]["temperature"]["rise_c"] = 0
json.dump(d, open("flat.json", "w"))
json.dump({"format": "gyrocal.model/1", "type": "thermal", "thermal": {"tref_c": 25, "tmin_c": -50, "tmax_c": 100,
           "lag_s": 0, "degree": 0, "coefficients_dps": [[0], [0], [0]]}}, open("nothing.json", "w"))
PY
"$g" simulate --static --hours 3.8333333 --device flat.json --seed 2 --out flat.csv >/dev/null
"$g" validate --thermal --model nothing.json --log flat.csv --json floor.check >/dev/null
python3 -c "
import json
d = json.load(open('floor.check'))
print('the floor (seed 2, one temperature, 13800 s): max - min %s, RMS %s deg/s' % (
    ', '.join('%.4f' % x for x in d['raw_drift_peak_to_peak_dps']), ', '.join('%.4f' % x for x in d['raw_drift_rms_dps'])))"
# PX4 moves its thermal offset only when the temperature has moved 1 C: that against per sample,
# on the held-out cycle, through the model without the lag.
python3 - <<'PY'
import csv, json
m = json.load(open("off.json"))["thermal"]
def bias(t, i):
    x = min(max(t, m["tmin_c"]), m["tmax_c"]) - m["tref_c"]
    return sum(c * x ** k for k, c in enumerate(m["coefficients_dps"][i]))
worst, ss, n, last = [0.0] * 3, [0.0] * 3, 0, None
with open("c2.csv") as f:
    rows = csv.reader(l for l in f if not l.startswith("#"))
    names = next(rows)
    k = names.index("temp")
    for r in rows:
        t = float(r[k])
        if last is None or abs(t - last) > 1.0:
            last = t
        for i in range(3):
            e = bias(last, i) - bias(t, i)
            worst[i] = max(worst[i], abs(e))
            ss[i] += e * e
        n += 1
print("PX4's 1 C steps on seed 2: up to %s deg/s behind per-sample evaluation, RMS %s deg/s" % (
    ", ".join("%.4f" % w for w in worst), ", ".join("%.4f" % (s / n) ** 0.5 for s in ss)))
PY
# A day at 100 Hz: -10 to 60 C and back at 0.1 C/min (24.8 h), fitted with the lag search.
"$g" plan --thermal --cycle --from-c -10 --to-c 60 --ramp-c-per-min 0.1 --soak-min 30 --out day.json >/dev/null
"$g" simulate --plan day.json --device mpu6050 --seed 3 --out day.csv >/dev/null
ls -l day.csv | awk '{printf "day.csv: %.0f MB\n", $5 / 1e6}'
/usr/bin/time -f "fit --thermal of the day: %e s, %M KiB at most" "$g" fit --thermal --log day.csv --out day-model.json >/dev/null
rm -f day.csv
