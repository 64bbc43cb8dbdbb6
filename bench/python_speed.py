#!/usr/bin/env python3
"""gyrocal's Python module against C++ and allantools, for bench/compare_python.sh.

  python_speed.py compensate MODEL.json   Model.compensate on 10 million (n, 3) samples, best of 5
  python_speed.py allan                   gyrocal.allan and allantools.oadev on 10 million samples,
                                          octave taus: times (best of 3) and agreement

allantools is imported when it can be (it is not a Debian package: give its folder in PYTHONPATH).
"""
import sys
import time

import numpy as np

import gyrocal

N = 10_000_000


def best(f, repeat):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return min(times)


def compensate(model_path):
    m = gyrocal.Model.load(model_path)
    raw = np.random.default_rng(1).standard_normal((N, 3))
    out = np.empty_like(raw)
    m.compensate(raw, out=out)  # the pages of out touched once
    t_out = best(lambda: m.compensate(raw, out=out), 5)
    t_new = best(lambda: m.compensate(raw), 5)
    t_one = best(lambda: m.compensate(raw, out=out, threads=1), 5)
    print(f"Model.compensate, out= given      {1e3 * t_out:8.1f} ms  {N / t_out / 1e6:7.1f} M samples/s")
    print(f"Model.compensate, a new array     {1e3 * t_new:8.1f} ms  {N / t_new / 1e6:7.1f} M samples/s")
    print(f"Model.compensate, out=, threads=1 {1e3 * t_one:8.1f} ms  {N / t_one / 1e6:7.1f} M samples/s")


def allan():
    x = np.random.default_rng(1).standard_normal(N)
    t_g = best(lambda: gyrocal.allan(x, 100.0), 3)
    t_t = best(lambda: gyrocal.allan(x, 100.0).terms, 3)
    a = gyrocal.allan(x, 100.0)
    print(f"gyrocal.allan, octave ({len(a.tau_s)} taus, with their intervals)         {1e3 * t_g:8.1f} ms")
    print(f"gyrocal.allan(...).terms (the IEEE 952 terms too: 10 taus a decade) {1e3 * t_t:8.1f} ms")
    try:
        import allantools
    except ImportError:
        print("allantools: not importable (not a Debian package; put its folder in PYTHONPATH to compare)")
        return
    t_a = best(lambda: allantools.oadev(x, rate=100.0, data_type="freq", taus="octave"), 3)
    taus, dev, _, _ = allantools.oadev(x, rate=100.0, data_type="freq", taus="octave")
    common = {round(t * 100): d for t, d in zip(taus, dev)}
    rel = [abs(d / common[m] - 1) for m, d in zip(np.round(a.tau_s * 100).astype(int), a.adev) if m in common]
    print(f"allantools {allantools.__version__} oadev, octave ({len(taus)} taus)              {1e3 * t_a:8.1f} ms")
    print(f"gyrocal is {t_a / t_g:.1f} times as fast ({t_a / t_t:.1f} with the terms); "
          f"the {len(rel)} common taus agree to {max(rel):.2g} relative")


if __name__ == "__main__":
    if sys.argv[1] == "compensate":
        compensate(sys.argv[2])
    else:
        allan()
