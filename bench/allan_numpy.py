#!/usr/bin/env python3
"""The obvious numpy version of the overlapping Allan deviation (cumulative sum, one slice
expression per tau), for gyrocal's comparison benchmark.

  allan_numpy.py speed N          time octave taus on N standard-normal samples (best of 3)
  allan_numpy.py check LOG JSON   compare with gyrocal allan --json on the same log's gx
"""
import json
import sys
import time

import numpy as np


def oadev(y, tau0, ms):
    x = np.concatenate(([0.0], np.cumsum(y - y[0]))) * tau0
    out = []
    for m in ms:
        d = x[2 * m:] - 2 * x[m:-m] + x[:-2 * m]
        out.append(np.sqrt(np.sum(d * d) / (2 * (m * tau0) ** 2 * len(d))))
    return np.array(out)


def octave(n):
    ms, m = [], 1
    while m <= (n - 1) // 2:
        ms.append(m)
        m *= 2
    return ms


if sys.argv[1] == "speed":
    n = int(sys.argv[2])
    y = np.random.default_rng(1).standard_normal(n)
    best = float("inf")
    for _ in range(3):
        start = time.perf_counter()
        oadev(y, 0.01, octave(n))
        best = min(best, time.perf_counter() - start)
    print(f"numpy {np.__version__}: octave overlapping ADEV of {n} samples, {len(octave(n))} taus: {best:.3f} s (best of 3)")
else:
    log, js = sys.argv[2], sys.argv[3]
    t, gx = np.loadtxt(log, delimiter=",", comments="#", skiprows=2, usecols=(0, 1), unpack=True)
    g = json.load(open(js))["gx"]
    ms = [int(round(tau / (t[1] - t[0]))) for tau in g["tau_s"]]
    ref = oadev(gx, t[1] - t[0], ms)
    rel = np.max(np.abs(np.array(g["adev"]) / ref - 1))
    print(f"gyrocal against numpy on {log} ({len(gx)} samples, {len(ms)} taus): largest relative difference {rel:.2e}")
    sys.exit(0 if rel < 1e-9 else 1)
