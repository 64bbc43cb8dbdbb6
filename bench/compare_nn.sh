#!/usr/bin/env bash
# Side-by-side: training the paper's 3-5-3 network with gyrocal and with scikit-learn's
# MLPRegressor (lbfgs, adam) on the demo's data, on raw samples and on plateau means.
#   bench/compare_nn.sh BUILD_DIR
set -euo pipefail
build=${1:-build/release}
gyrocal="$build/gyrocal"
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/nn
mkdir -p "$work"
"$gyrocal" demo --out "$work/demo" --seed 1 >/dev/null 2>&1
d="$work/demo"
echo "--- gyrocal, raw samples (wall time including reading the log)"
/usr/bin/time -f "wall_s %e" "$gyrocal" fit --log "$d/calibration.csv" --model nn --samples raw --divide plateau \
  --out "$work/nn-raw.json" --no-plots | sed -n '3,4p'
"$gyrocal" validate --model "$work/nn-raw.json" --log "$d/validation.csv" | grep -A3 "^Mean absolute"
echo "--- gyrocal, plateau means"
hyperfine --warmup 2 --runs 10 "$gyrocal fit --means $d/means.csv --model nn --out $work/nn-means.json --no-plots"
echo "--- scikit-learn, raw samples"
/usr/bin/python3 "$(dirname "$0")/sklearn_nn.py" "$d/calibration.csv" "$d/means.csv" "$d/validation-means.csv" raw
echo "--- scikit-learn, plateau means"
/usr/bin/python3 "$(dirname "$0")/sklearn_nn.py" "$d/calibration.csv" "$d/means.csv" "$d/validation-means.csv" means
