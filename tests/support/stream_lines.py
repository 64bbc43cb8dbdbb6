#!/usr/bin/env python3
"""A gyrocal log (t,gx,gy,gz,ax,ay,az,temp in s, deg/s, m/s^2, deg C) as the lines of gyrocal's
stream (docs/file-formats.md), in an MPU-6050's counts at +-250 deg/s and +-2 g, saturated to 16
bits, as the sketch firmware/arduino/gyrocal_stream sends them: for the tests of record and guide.

    stream_lines.py LOG > LINES
"""
import csv
import sys


def counts(value, per_unit):
    return max(-32768, min(32767, round(value * per_unit)))


def main():
    rows = csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#"))
    print("gyrocal_stream starting")
    print("# gyrocal-stream/1 sensor=MPU-6050 fs_dps=250 fs_g=2 dlpf_cfg=1 dlpf_hz=188 lsb_per_dps=131 "
          "lsb_per_g=16384 odr_hz=100 temp_lsb_per_c=340 temp_offset_c=36.53")
    for seq, r in enumerate(rows):
        g = [counts(float(r[k]), 131) for k in ("gx", "gy", "gz")]
        a = [counts(float(r[k]) / 9.80665, 16384) for k in ("ax", "ay", "az")]
        temp = counts(float(r["temp"]) - 36.53, 340)
        print(f"{round(float(r['t']) * 1e6)},{seq}," + ",".join(str(v) for v in g + a + [temp]))


if __name__ == "__main__":
    main()
