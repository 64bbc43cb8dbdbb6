#!/usr/bin/env bash
# Side by side: the Google Benchmark suite of two builds (an earlier commit's and this one's) in
# one sitting, alternating A B A B so that the machine's drift hits both alike, and a table of
# each benchmark's median real time, A against B.
#   bench/compare_builds.sh OLD_BENCH NEW_BENCH [ROUNDS] [FILTER]
# OLD_BENCH and NEW_BENCH are gyrocal_bench programs (build/release/bench/gyrocal_bench of each
# tree); ROUNDS (default 2) runs of each; FILTER a --benchmark_filter regular expression.
# Needs python3 (scripts/install-deps --bench).
set -euo pipefail
old=$1
new=$2
rounds=${3:-2}
filter=${4:-.}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for ((r = 1; r <= rounds; ++r)); do
  for side in old new; do
    prog=$old
    [[ $side == new ]] && prog=$new
    echo "round $r: $side ($prog)" >&2
    "$prog" --benchmark_min_time=0.5 --benchmark_filter="$filter" --benchmark_format=json \
      --benchmark_out="$out/$side-$r.json" --benchmark_out_format=json >/dev/null
  done
done
python3 - "$out" "$rounds" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
times = {"old": {}, "new": {}}
units = {}
for side in times:
    for r in range(1, rounds + 1):
        for b in json.load(open(f"{out}/{side}-{r}.json"))["benchmarks"]:
            times[side].setdefault(b["name"], []).append(b["real_time"])
            units[b["name"]] = b["time_unit"]
print(f"| benchmark | before ({rounds} runs, median) | after | after / before |")
print("| --- | --- | --- | --- |")
for name in times["old"]:
    if name not in times["new"]:
        continue
    a, b = statistics.median(times["old"][name]), statistics.median(times["new"][name])
    spread = lambda v: (max(v) - min(v)) / statistics.median(v) if len(v) > 1 else 0.0
    print(f"| {name} | {a:.4g} {units[name]} (spread {spread(times['old'][name]):.0%}) | "
          f"{b:.4g} {units[name]} (spread {spread(times['new'][name]):.0%}) | {b / a:.3f} |")
PY
