"""Wall time of pandas.read_csv on a gyrocal log, best of N runs (Debian's python3-pandas).

    /usr/bin/python3 bench/pandas_read.py FILE [RUNS]
"""
import sys
import time

import pandas

path = sys.argv[1]
runs = int(sys.argv[2]) if len(sys.argv) > 2 else 3
best = float("inf")
rows = 0
for _ in range(runs):
    t0 = time.perf_counter()
    frame = pandas.read_csv(path, comment="#")
    best = min(best, time.perf_counter() - t0)
    rows = len(frame)
print(f"rows {rows}")
print(f"pandas_read_csv_s {best:.3f}")
print(f"pandas_version {pandas.__version__}")
