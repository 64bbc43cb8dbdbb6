#!/usr/bin/env bash
# gyrocal report's cost on the demo (the goal: under 0.3 s on top of the demo, under 1 MB): runs
# the demo once, then writes its page again from the demo's files RUNS times (default 10) and
# prints the median wall time, the largest resident set and the page's size. There is no peer:
# no other calibration tool writes one self-contained page (Kalibr and PX4's thermal script write
# PDFs of their own plots through matplotlib).
#   bench/report_time.sh BUILD [RUNS]
set -euo pipefail
g="$(cd "$1" && pwd)/gyrocal"
runs=${2:-10}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$g" demo --out demo > /dev/null 2>&1
for k in $(seq "$runs"); do
  /usr/bin/time -f "%e %M" -a -o times.txt "$g" report --model demo/linear.json --model demo/nn.json \
    --means demo/means.csv --validation demo/results.json --compare demo/compare.json --out "r$k.html" > /dev/null
done
sort -n times.txt | awk -v n="$runs" -v size="$(stat -c %s demo/report.html)" '
  { t[NR] = $1; if ($2 > m) m = $2 }
  END { printf "report of the demo: median %.3f s over %d runs, max RSS %d KB; demo/report.html %d bytes\n", t[int((n + 1) / 2)], n, m, size }'
