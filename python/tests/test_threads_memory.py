"""The GIL released while gyrocal computes, and arrays used in place: proven by interleaving and by
the memory numpy allocates (tracemalloc traces numpy's buffers)."""
import sys
import threading
import time
import tracemalloc

import numpy as np

import gyrocal
from conftest import read_json


def model(rate_table):
    return gyrocal.Model.load(str(rate_table / "linear.json"))


def peak_bytes(f):
    """The most memory Python and numpy allocated while f ran, above what was allocated before."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        result = f()
        return tracemalloc.get_traced_memory()[1] - base, result
    finally:
        tracemalloc.stop()


def test_c_contiguous_float64_is_not_copied(rate_table):
    m = model(rate_table)
    n = 2_000_000
    raw = np.random.default_rng(1).standard_normal((n, 3))
    size = raw.nbytes  # 48 MB
    peak, w = peak_bytes(lambda: m.compensate(raw))
    assert size <= peak < 1.2 * size, peak  # the output alone
    out = np.empty_like(raw)
    peak, _ = peak_bytes(lambda: m.compensate(raw, out=out))
    assert peak < 0.05 * size, peak  # nothing
    # what is not C-contiguous float64 is converted once: the copy shows
    fortran = np.asfortranarray(raw)
    peak, w2 = peak_bytes(lambda: m.compensate(fortran, out=out))
    assert size <= peak < 1.2 * size, peak
    assert np.array_equal(out, w)
    peak, _ = peak_bytes(lambda: m.compensate(raw.astype(np.float32), out=out))
    assert peak >= size, peak
    x = raw[:, 0].copy()
    peak, _ = peak_bytes(lambda: gyrocal.allan(x, 100.0))
    assert peak < 0.05 * x.nbytes, peak
    peak, _ = peak_bytes(lambda: gyrocal.allan(raw[:, 0], 100.0))  # a strided view: converted once
    assert peak >= x.nbytes, peak


def test_the_gil_is_released_while_compensating(rate_table):
    """While a thread is inside compensate, Python code runs on the main thread.

    The switch interval is made so long that no thread gives the GIL up on a timer: the main
    thread can count only while the other is inside a call that released it."""
    m = model(rate_table)
    raw = np.random.default_rng(2).standard_normal((6_000_000, 3))
    counter = [0]
    seen = {}
    inside = threading.Event()
    done = threading.Event()

    def work():
        inside.set()
        before = counter[0]
        m.compensate(raw, threads=1)
        seen["during"] = counter[0] - before
        done.set()

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1000.0)
    try:
        t = threading.Thread(target=work)
        t.start()
        inside.wait()
        while not done.is_set():
            counter[0] += 1
            time.sleep(0)  # gives the GIL to the other thread when it wants it back
        t.join()
    finally:
        sys.setswitchinterval(interval)
    # With the GIL held the main thread could not count at all while compensate ran.
    assert seen["during"] > 100, seen


def test_two_threads_compensate_at_once(rate_table):
    m = model(rate_table)
    rng = np.random.default_rng(3)
    a, b = rng.standard_normal((1_000_000, 3)), rng.standard_normal((1_000_000, 3))
    ref_a, ref_b = m.compensate(a, threads=1), m.compensate(b, threads=1)
    results = {}
    threads = [threading.Thread(target=lambda k=k, x=x: results.__setitem__(k, m.compensate(x)))
               for k, x in (("a", a), ("b", b))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert np.array_equal(results["a"], ref_a) and np.array_equal(results["b"], ref_b)
    doc = read_json(rate_table / "linear.json")
    K = np.array(doc["K"]) if "K" in doc else None
    if K is not None:
        bias = np.array(doc["bias_dps"])
        assert np.allclose(np.linalg.solve(K, (a[:5] - bias).T).T, ref_a[:5], atol=1e-9)
