#!/usr/bin/python3
"""The multi-position calibration (Tedaldi, Pretto, Menegatti, ICRA 2014) written the obvious
way with numpy and scipy.optimize.least_squares, as a peer for gyrocal fit --procedure
multi-position: the same two stages on the same static intervals (gyrocal's, from
fit --intervals), so that the time and the result can be set side by side.

    multiposition_scipy.py SESSION.csv INTERVALS.csv

Prints K (the gyro's scale and cross-axis matrix), the diagonal of K_a and the time taken."""
import sys
import time

import numpy as np
from scipy.optimize import least_squares

G0 = 9.80665


def rotation_of(rates_dps, dt):
    """Quaternion (w, x, y, z) of body rates held over dt, exact exponential per sample."""
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for w, h in zip(np.radians(rates_dps), dt):
        angle = np.linalg.norm(w) * h
        if angle < 1e-12:
            dq = np.array([1.0, *(0.5 * w * h)])
        else:
            axis = w / np.linalg.norm(w)
            dq = np.array([np.cos(angle / 2), *(np.sin(angle / 2) * axis)])
        a, b = q, dq
        q = np.array([a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
                      a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
                      a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
                      a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]])
    return q / np.linalg.norm(q)


def matrix_of(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def main():
    start = time.perf_counter()
    with open(sys.argv[1]) as f:
        lines = [line for line in f if not line.startswith("#")]
    data = np.genfromtxt(lines, delimiter=",", names=True)
    iv = np.genfromtxt(sys.argv[2], delimiter=",", names=True)
    t = data["t"]
    gyro = np.column_stack([data["gx"], data["gy"], data["gz"]])
    accel = np.column_stack([data["ax"], data["ay"], data["az"]])
    first = iv["first_row"].astype(int)
    last = iv["last_row"].astype(int)
    means = np.array([accel[a:b + 1].mean(axis=0) for a, b in zip(first, last)])

    def lower(p):
        return np.array([[p[3], 0, 0], [p[4], p[5], 0], [p[6], p[7], p[8]]])

    def accel_residual(p):
        f = np.linalg.solve(lower(p), (means - p[:3]).T).T
        return np.linalg.norm(f, axis=1) - G0

    s0 = np.median(np.linalg.norm(means, axis=1)) / G0
    a = least_squares(accel_residual, [0, 0, 0, s0, 0, s0, 0, 0, s0], method="lm")
    Ka = lower(a.x)
    up = np.linalg.solve(Ka, (means - a.x[:3]).T).T
    up /= np.linalg.norm(up, axis=1)[:, None]

    bias = gyro[first[0]:last[0] + 1].mean(axis=0)
    motions = []
    for k in range(1, len(first)):
        r0, r1 = last[k - 1], first[k]
        if np.any(np.abs(gyro[r0:r1 + 1]) >= 250):
            continue  # saturated, as gyrocal leaves it out
        motions.append((gyro[r0:r1] - bias, np.diff(t[r0:r1 + 1]), up[k - 1], up[k]))

    def gyro_residual(p):
        M = p.reshape(3, 3)
        out = []
        for rates, dt, u0, u1 in motions:
            R = matrix_of(rotation_of(rates @ M.T, dt))
            out.append(R.T @ u0 - u1)
        return np.concatenate(out)

    g = least_squares(gyro_residual, np.eye(3).ravel(), method="lm")
    K = np.linalg.inv(g.x.reshape(3, 3))
    elapsed = time.perf_counter() - start
    np.set_printoptions(precision=6, suppress=True)
    print("K =", K.tolist())
    print("K_a diagonal =", np.diag(Ka).tolist())
    print(f"motions {len(motions)}, gyro evaluations {g.nfev}, time {elapsed:.2f} s")


if __name__ == "__main__":
    main()
