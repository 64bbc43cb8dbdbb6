#!/usr/bin/env bash
# gyrocal record's cost: the CPU it takes to keep up with gyrocal's stream at 1 kHz (the goal:
# under 5 % of one core), from a device on a pseudo-terminal (tests/support/serial_device.py),
# for SECONDS of samples (default 30). Prints the samples, the achieved rate, and record's user and
# system CPU time as a share of the wall time it ran.
#   bench/record_cpu.sh BUILD [SECONDS] [RATE_HZ]
set -euo pipefail
g="$(cd "$1" && pwd)/gyrocal"
seconds=${2:-30}
rate=${3:-1000}
src=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
work=$(mktemp -d)
device=
trap 'kill "$device" 2> /dev/null; rm -rf "$work"' EXIT
cd "$work"
python3 - "$seconds" "$rate" > stream.txt << 'PY'
import sys
seconds, rate = float(sys.argv[1]), float(sys.argv[2])
print("# gyrocal-stream/1 sensor=MPU-6050 fs_dps=250 lsb_per_dps=131 lsb_per_g=16384 odr_hz=%g temp_lsb_per_c=340 temp_offset_c=36.53" % rate)
for k in range(int(seconds * rate)):
    print("%d,%d,%d,%d,%d,%d,%d,%d,%d" % (k * 1e6 / rate, k, -65 + k % 11, 262 - k % 7, -13 + k % 3, 16 + k % 5, -8, 16384 - k % 13, -1200 + k % 2))
PY
exec {feed}< <(exec python3 "$src/tests/support/serial_device.py" stream.txt "$(python3 -c "print(1 / $rate)")")
device=$!
read -r -u "$feed" port
/usr/bin/time -f "%U %S %e" -o time.txt "$g" record --port "$port" --out rec.csv > out.txt 2> err.txt
read -r user sys wall < time.txt
samples=$(grep -c '^[0-9]' rec.csv)
python3 - "$user" "$sys" "$wall" "$samples" "$seconds" "$rate" << 'PY'
import sys
user, sys_, wall, samples, seconds, rate = map(float, sys.argv[1:])
print("gyrocal record, gyrocal stream at %g Hz for %g s: %d samples (%d sent)" % (rate, seconds, samples, seconds * rate))
print("  CPU: user %.2f s + system %.2f s over %.2f s of wall time: %.2f %% of one core" % (user, sys_, wall, 100 * (user + sys_) / wall))
PY
grep "achieved rate" out.txt
