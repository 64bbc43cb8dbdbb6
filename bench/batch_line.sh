#!/usr/bin/env bash
# gyrocal batch on a simulated line: N multi-position units of 230 s at 100 Hz (the built-in
# mpu6050-hand profile, each unit with its own bias and scale factors, every 50th with its x
# scale 6 % off), each with its model and its f32 C header, into SQLite; on 1 job and on 2, in
# one sitting. Prints the wall time, the time per unit and where it goes, the scaling, the
# database's size per unit, and the confusion table against the simulator's truth.
#   bench/batch_line.sh BUILD_DIR [N] [WORK_DIR]
# JOBS="2" runs only the 2-job batch (the scaling then is not measured).
set -euo pipefail
build=${1:-build/release}
n=${2:-1000}
work=${3:-/tmp/gyrocal-batch-bench}
gyrocal="$(cd "$build" && pwd)/gyrocal"
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
mkdir -p "$work"
cd "$work"
"$gyrocal" plan --procedure multi-position --out mp.json > /dev/null
start=$(date +%s.%N)
python3 "$here/../tests/support/line_units.py" "$gyrocal" mp.json logs "$n" --defect-every 50
echo "simulated the units missing of $n in $(echo "$(date +%s.%N) - $start" | bc) s"
cat > line.json << 'JSON'
{
  "format": "gyrocal.batch/1",
  "name": "benchmark line",
  "procedure": "multi-position",
  "serial": {"from": "file-name", "pattern": "unit-([A-Z0-9]+)\\.csv"},
  "outputs": {"model": true, "c_header": "f32"},
  "limits": [
    {"figure": "gyro_bias_dps", "max": 5},
    {"figure": "gyro_scale_error_percent", "max": 3},
    {"figure": "gyro_cross_axis_percent", "max": 2},
    {"figure": "accel_bias_mps2", "max": 1.5},
    {"figure": "accel_scale_error_percent", "max": 3},
    {"figure": "gyro_noise_density_dps_per_rthz", "max": 0.05},
    {"figure": "gyro_bias_instability_dps", "max": 0.05},
    {"figure": "gravity_residual_rms_mps2", "max": 0.05}
  ]
}
JSON
ls logs/unit-*.csv | head -n "$n" > list.txt
jobs_list=${JOBS:-1 2}
for jobs in $jobs_list; do
  rm -rf "units-$jobs" "line-$jobs.sqlite"*
  /usr/bin/time -f "%e s wall, %U s user, %M KB peak" -o "time-$jobs.txt" \
    "$gyrocal" batch --spec line.json --logs $(tr '\n' ' ' < list.txt) --db "line-$jobs.sqlite" --out-dir "units-$jobs" --jobs "$jobs" --quiet 2> "out-$jobs.txt" > "out-$jobs.txt"
  echo "jobs $jobs: $(cat "time-$jobs.txt")"
  cat "out-$jobs.txt"
done
w2=$(cut -d' ' -f1 time-2.txt)
w1=$w2
[[ $jobs_list == *1* ]] && w1=$(cut -d' ' -f1 time-1.txt)
bytes=$(stat -c %s line-2.sqlite)
python3 - "$n" "$w1" "$w2" "$bytes" << 'PY'
import csv, sqlite3, sys
n, w1, w2, size = int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
if w1 != w2:
    print(f"units {n}: 1 job {w1:.1f} s ({w1 / n:.3f} s a unit), 2 jobs {w2:.1f} s ({w2 / n:.3f} s a unit); scaling {w1 / w2:.2f}x")
else:
    print(f"units {n}: 2 jobs {w2:.1f} s ({w2 / n:.3f} s a unit)")
print(f"10,000 units at this rate on 2 jobs: {10000 * w2 / n / 60:.1f} min")
print(f"database {size / 1e6:.2f} MB, {size / n / 1e3:.1f} kB a unit; 10,000 units: {10000 * size / n / 1e6:.0f} MB")
truth = {r["serial"]: r["defect"] == "1" for r in csv.DictReader(open("logs/truth.csv"))}
got = dict(sqlite3.connect("line-2.sqlite").execute("SELECT serial, verdict FROM runs"))
t = {(d, v): 0 for d in (True, False) for v in ("pass", "fail")}
for s, v in got.items():
    t[(truth[s], v)] += 1
print(f"confusion: defective units {t[(True, 'fail')]} failed, {t[(True, 'pass')]} passed; good units {t[(False, 'fail')]} failed, {t[(False, 'pass')]} passed")
PY
