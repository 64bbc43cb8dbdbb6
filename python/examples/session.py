#!/usr/bin/env python3
"""docs/python.md's session as one script: a real MPU-6050's noise, its hand-held calibration, a
turn compensated with it, and the C header for its firmware.

  python3 python/examples/session.py [OUT_DIR]     (PYTHONPATH=build/release/python)

Reads the recordings in tests/data/mpu6050-hand/ and writes allan.png and imu.h to OUT_DIR.
"""
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")  # a file, not a window; a notebook leaves this out
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import gyrocal  # noqa: E402

DATA = pathlib.Path(__file__).resolve().parents[2] / "tests" / "data" / "mpu6050-hand"
out = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else ".")

# 1. A real recording: 449 s of an MPU-6050 at rest.
still = gyrocal.read_log(str(DATA / "static_tinit_449s.csv"))
print(still)
print(f"rate {still.rate_hz:.2f} Hz, gx mean {still.gx.mean():.4f} deg/s")

# 2. Its noise: the Allan deviation of each gyro axis, and the IEEE 952 terms.
fig, ax = plt.subplots(figsize=(6, 4))
for name in ("gx", "gy", "gz"):
    a = gyrocal.allan(still[name], still.rate_hz)
    ax.loglog(a.tau_s, a.adev, label=name)
    ax.fill_between(a.tau_s, a.adev_low, a.adev_high, alpha=0.25)
    t = a.terms
    print(f"{name}: angle random walk {t['angle_random_walk_deg_rth']:.3f} deg/sqrt(h), "
          f"bias instability {t['bias_instability_dph']:.2f} deg/h at {t['bias_instability_tau_s']:.1f} s")
ax.set_xlabel("tau (s)")
ax.set_ylabel("Allan deviation (deg/s)")
ax.grid(True, which="both", alpha=0.3)
ax.legend()
fig.tight_layout()
fig.savefig(out / "allan.png", dpi=100)

# 3. A hand-held calibration: the multi-position session, no rate table.
session = gyrocal.read_log(str(DATA / "multipos_calibration.csv"))
cal = gyrocal.fit_procedure(session, "multi-position")
doc = cal.model.to_dict()
print(f"{cal.static_intervals} rests, {cal.motions_used} motions between them")
print("gyro bias (deg/s):", np.round(doc["bias_dps"], 4))
print("gyro K:\n", np.round(np.array(doc["K"]), 4))

# 4. Compensation: the recorded 90 deg turn about x, raw and calibrated.
turn = gyrocal.read_log(str(DATA / "rot_90deg_x.csv"))
raw = turn.gyro()
rate = cal.model.compensate(raw)  # (n, 3) deg/s, raw read in place
dt = np.diff(turn.t, prepend=turn.t[0])
print(f"turn about x: raw {np.sum(raw[:, 0] * dt):.2f} deg, calibrated {np.sum(rate[:, 0] * dt):.2f} deg")

# 5. The export: a C header for the firmware, f32, checked against the library before it is written.
header = cal.model.export_c(numeric="f32", prefix="imu", header_name="imu.h")
(out / "imu.h").write_text(header)
print(f"imu.h: {len(header)} bytes, imu_compensate() and imu_self_test()")
