#!/usr/bin/env bash
# gyrocal's Python module side by side with the C++ library and with allantools, in one sitting:
# Model.compensate on 10 million samples against the library's batch path (BM_Compensate10M), and
# gyrocal.allan against allantools' oadev (octave taus, 10 million samples).
#   bench/compare_python.sh BUILD_DIR [ALLANTOOLS_DIR]
# ALLANTOOLS_DIR: a folder holding the allantools package (it is not a Debian package; PyPI is not
# reachable from every machine). Without it the allantools rows are skipped, and say so.
set -euo pipefail
build=${1:-build/release}
here=$(dirname "$0")
work=${GYROCAL_BENCH_DIR:-/tmp/gyrocal-bench}/python
mkdir -p "$work"
export PYTHONPATH="$build/python${2:+:$2}"
"$build/gyrocal" plan --max-dps 100 --hold-s 15 --out "$work/plan.json" > /dev/null
"$build/gyrocal" simulate --plan "$work/plan.json" --out "$work/log.csv" > /dev/null
"$build/gyrocal" segment --log "$work/log.csv" --out "$work/means.csv" > /dev/null
"$build/gyrocal" fit --means "$work/means.csv" --out "$work/linear.json" > /dev/null
echo "--- C++: the library's batch path, 10 million samples (0: columns, 1: rows as the module passes them)"
"$build/bench/gyrocal_bench" --benchmark_filter='BM_Compensate10M|BM_AllanOctave/0' --benchmark_min_time=1
echo "--- Python"
/usr/bin/python3 "$here/python_speed.py" compensate "$work/linear.json"
/usr/bin/python3 "$here/python_speed.py" allan
