#!/usr/bin/env bash
# Side-by-side: training the paper's 3-5-3 network with gyrocal and with scikit-learn's
# MLPRegressor (lbfgs, adam), on raw samples and on plateau means, for the demo's device (paper)
# and the mpu6050 profile. gyrocal trains on raw samples both ways: on their per-plateau
# statistics (the default) and on every sample in every epoch (--raw-loss exact).
#   bench/compare_nn.sh BUILD_DIR
set -euo pipefail
build=${1:-build/release}
gyrocal="$build/gyrocal"
root=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/nn
here=$(dirname "$0")
for device in paper mpu6050; do
  work="$root/$device"
  mkdir -p "$work"
  "$gyrocal" demo --out "$work/demo" --seed 1 --device "$device" >/dev/null 2>&1
  d="$work/demo"
  echo "=== device $device"
  for loss in statistics exact; do
    echo "--- gyrocal, raw samples, --raw-loss $loss (wall time including reading the log)"
    /usr/bin/time -f "wall_s %e" "$gyrocal" fit --log "$d/calibration.csv" --model nn --samples raw --divide plateau \
      --raw-loss "$loss" --out "$work/nn-raw-$loss.json" --no-plots | sed -n '3,4p'
    "$gyrocal" validate --model "$work/nn-raw-$loss.json" --log "$d/validation.csv" | grep -A2 "^Mean absolute"
  done
  echo "--- gyrocal, plateau means"
  hyperfine --warmup 2 --runs 10 "$gyrocal fit --means $d/means.csv --model nn --out $work/nn-means.json --no-plots"
  "$gyrocal" fit --means "$d/means.csv" --model nn --out "$work/nn-means.json" --no-plots | sed -n '4p'
  "$gyrocal" validate --model "$work/nn-means.json" --log "$d/validation.csv" | grep -A2 "^Mean absolute"
  echo "--- scikit-learn, raw samples"
  /usr/bin/python3 "$here/sklearn_nn.py" "$d/calibration.csv" "$d/means.csv" "$d/validation-means.csv" raw
  echo "--- scikit-learn, plateau means"
  /usr/bin/python3 "$here/sklearn_nn.py" "$d/calibration.csv" "$d/means.csv" "$d/validation-means.csv" means
done
