"""scikit-learn's MLPRegressor on the same data as `gyrocal fit --model nn` (Debian's python3-sklearn).

    /usr/bin/python3 bench/sklearn_nn.py CALIBRATION_LOG MEANS VALIDATION_MEANS [raw|means]

Trains a 3-5-3 tanh network (lbfgs, then adam) on the raw samples inside the plateaus of the
calibration log (or on the plateau means), with inputs and targets scaled to [-1, 1] from their
ranges as gyrocal does, and prints wall time (reading the log included for raw samples), the
validation errors on the rotated axis in the low (|rate| <= 5 deg/s) and high band, and the
prediction throughput.
"""
import sys
import time

import numpy as np
import pandas
import sklearn
from sklearn.neural_network import MLPRegressor

log_path, means_path, val_path = sys.argv[1:4]
mode = sys.argv[4] if len(sys.argv) > 4 else "raw"


def scale(a, lo, hi):
    rng = np.where(hi > lo, hi - lo, 1.0)
    return np.where(hi > lo, 2.0 * (a - lo) / rng - 1.0, 0.0)


def unscale(u, lo, hi):
    return lo + (u + 1.0) * 0.5 * (hi - lo)


val = pandas.read_csv(val_path, comment="#")
val_x = val[["gx", "gy", "gz"]].to_numpy()
val_w = val[["wx", "wy", "wz"]].to_numpy()
axis = val["axis"].map({"x": 0, "y": 1, "z": 2}).to_numpy()
low = np.abs(val["rate_dps"].to_numpy()) <= 5.0

for solver in ("lbfgs", "adam"):
    t0 = time.perf_counter()
    means = pandas.read_csv(means_path, comment="#")
    if mode == "raw":
        log = pandas.read_csv(log_path, comment="#")
        t = log["t"].to_numpy()
        g = log[["gx", "gy", "gz"]].to_numpy()
        xs, ys = [], []
        for row in means.itertuples():
            a = np.searchsorted(t, row.t_start_s, "left")
            b = np.searchsorted(t, row.t_end_s, "right")
            xs.append(g[a:b])
            ys.append(np.tile([row.wx, row.wy, row.wz], (b - a, 1)))
        x = np.vstack(xs)
        y = np.vstack(ys)
    else:
        x = means[["gx", "gy", "gz"]].to_numpy()
        y = means[["wx", "wy", "wz"]].to_numpy()
    xlo, xhi, ylo, yhi = x.min(0), x.max(0), y.min(0), y.max(0)
    net = MLPRegressor(hidden_layer_sizes=(5,), activation="tanh", solver=solver, random_state=1)
    net.fit(scale(x, xlo, xhi), scale(y, ylo, yhi))
    seconds = time.perf_counter() - t0
    pred = unscale(net.predict(scale(val_x, xlo, xhi)), ylo, yhi)
    err = np.abs(pred[np.arange(len(axis)), axis] - val_w[np.arange(len(axis)), axis])
    # Prediction throughput on a million samples.
    big = np.tile(scale(x[:1000], xlo, xhi), (1000, 1))
    p0 = time.perf_counter()
    net.predict(big)
    rate = len(big) / (time.perf_counter() - p0)
    print(f"{solver}: samples {len(x)}, wall_s {seconds:.2f}, iterations {net.n_iter_}, "
          f"low_band_dps {err[low].mean():.4f}, high_band_dps {err[~low].mean():.4f}, "
          f"predict_samples_per_s {rate:.3g}")
print(f"sklearn_version {sklearn.__version__}")
