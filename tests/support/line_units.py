#!/usr/bin/env python3
"""A simulated production line for the tests and benchmarks of gyrocal batch: N units, each the
built-in mpu6050-hand profile with a bias and scale factors of its own, simulated through one
plan by gyrocal simulate at the unit's seed. A share of them (--defect-every K: units K, 2K, ...)
get an x scale factor 6 % off, which a 3 % limit must catch.

    line_units.py GYROCAL PLAN OUT_DIR N [--first I] [--defect-every K] [--jobs J]

Each unit's log is OUT_DIR/unit-SERIAL.csv (serial U00001 ...), kept when it is there already
(a unit's profile depends on its number alone); OUT_DIR/truth.csv gives each serial's profile
values and whether it was made defective.
"""
import concurrent.futures
import json
import os
import random
import subprocess
import sys


def main():
    args = sys.argv[1:]
    opt = {"--first": 1, "--defect-every": 0, "--jobs": os.cpu_count() or 1}
    for key in list(opt):
        if key in args:
            i = args.index(key)
            opt[key] = int(args[i + 1])
            del args[i:i + 2]
    gyrocal, plan, out, n = args[0], args[1], args[2], int(args[3])
    os.makedirs(out, exist_ok=True)
    here = os.path.dirname(os.path.abspath(__file__))
    profile = json.load(open(os.path.join(here, "..", "..", "data", "devices", "mpu6050-hand.json")))
    jobs, truth = [], []
    for k in range(opt["--first"], opt["--first"] + n):
        rng = random.Random(k)
        serial = f"U{k:05d}"
        p = json.loads(json.dumps(profile))
        g = p["gyro"]
        g["bias_dps"] = [max(-4, min(4, rng.gauss(0, 1.5))) for _ in range(3)]
        for i in range(3):
            g["scale_misalignment"][i][i] = 1 + max(-0.012, min(0.012, rng.gauss(0, 0.005)))
        defect = opt["--defect-every"] > 0 and k % opt["--defect-every"] == 0
        if defect:
            g["scale_misalignment"][0][0] = 1.06
        p["name"] = f"line unit {serial}"
        truth.append((serial, g["scale_misalignment"][0][0], g["scale_misalignment"][1][1],
                      g["scale_misalignment"][2][2], *g["bias_dps"], int(defect)))
        if os.path.exists(os.path.join(out, f"unit-{serial}.csv")):
            continue
        path = os.path.join(out, f"profile-{serial}.json")
        json.dump(p, open(path, "w"))
        jobs.append([gyrocal, "simulate", "--plan", plan, "--device", path, "--seed", str(k),
                     "--out", os.path.join(out, f"unit-{serial}.csv")])
    with concurrent.futures.ThreadPoolExecutor(opt["--jobs"]) as pool:
        for r in pool.map(lambda c: subprocess.run(c, capture_output=True, text=True), jobs):
            if r.returncode != 0:
                sys.exit(r.stderr)
    for job in jobs:
        os.remove(job[5])
    with open(os.path.join(out, "truth.csv"), "w") as f:
        f.write("serial,kxx,kyy,kzz,bx_dps,by_dps,bz_dps,defect\n")
        for t in truth:
            f.write(",".join(str(v) for v in t) + "\n")


if __name__ == "__main__":
    main()
