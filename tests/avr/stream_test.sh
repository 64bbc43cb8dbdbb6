#!/usr/bin/env bash
# The whole chain without hardware, from the register reads to the calibration: the simulator's
# hand-held session served by an MPU-6050 model on simavr's I2C bus (tests/avr/mpu6050_board.cpp),
# read by gyrocal's Arduino sketch, sent over its UART to a pty, recorded by gyrocal record and
# fitted. The recorded counts must be the simulator's samples, none dropped, and the calibration
# the one the simulator's file gives. A build of the sketch asked for 1 kHz over 115200 baud
# cannot send every sample: record must count every one it lost.
#   tests/avr/stream_test.sh GYROCAL BOARD SKETCH_BUILD (its default/ and overrun/ ELF files)
set -u
harness="$(cd "$(dirname "${BASH_SOURCE[0]}")/../e2e" && pwd)/harness.sh"
gyrocal="$1"
board="$2"
elf_default="$3/default/gyrocal_stream.elf"
elf_overrun="$3/overrun/gyrocal_stream.elf"
dir=$(mktemp -d)
boards=()
trap 'kill "${boards[@]}" 2> /dev/null; rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=../e2e/harness.sh
source "$harness"
need_pty arduino_stream

# starts the board with a sketch, samples, a name for its account and its chip options; sets port
start_board() {
  exec {feed}< <(exec "$board" "$1" "$2" "${@:4}" 2> "board-$3.txt")
  boards+=($!)
  read -r -u "$feed" port
}

check "plan a Ferraris session" "$gyrocal" plan --procedure ferraris --out ferraris.json
check "simulate it at the sketch's 200 Hz" "$gyrocal" simulate --plan ferraris.json --device mpu6050-hand \
  --sample-rate-hz 200 --out simulated.csv

start_board "$elf_default" simulated.csv default
check "record the sketch on simavr" "$gyrocal" record --port "$port" --baud 500000 --out recorded.csv
check "it ends with the board" grep -q "ended by the device closed the port" last-out.txt
check "no sample dropped" grep -q " 0 dropped (by sequence number), 0 restarts" last-out.txt
check "nothing skipped after the header" grep -q "0 banner lines, 0 corrupt lines" last-out.txt
check "the sketch's header: the chip, its scales and rate" \
  grep -q "^# declared: sensor=MPU-6050 who_am_i=0x68 fs_dps=250 fs_g=2 dlpf_cfg=1 dlpf_hz=188 lsb_per_dps=131 lsb_per_g=16384 odr_hz=200 temp_lsb_per_c=340 temp_offset_c=36.53" recorded.csv
check "the board's own account" grep -q "samples served" board-default.txt
# The recorded samples are the simulator's, in counts, in order, 5 ms apart by the sketch's micros().
check "the simulator's samples, read back from the chip's registers" python3 - recorded.csv simulated.csv << 'PY'
import csv, sys
def rows(path):
    return list(csv.DictReader(l for l in open(path) if not l.startswith("#")))
rec, sim = rows(sys.argv[1]), rows(sys.argv[2])
def counts(r):
    return tuple(round(float(r[k]) * 131) for k in ("gx", "gy", "gz")) + tuple(
        round(float(r[k]) / 9.80665 * 16384) for k in ("ax", "ay", "az")) + (round((float(r["temp"]) - 36.53) * 340),)
want = [counts(r) for r in sim]
got = [counts(r) for r in rec]
first = want.index(got[0]) if got[0] in want else -1
assert first >= 0, "the first recorded sample is not one of the simulator's"
assert got == want[first:first + len(got)], "the recorded samples are not the simulator's, in order"
assert len(got) > 0.98 * len(want), f"{len(got)} of {len(want)} samples"
dt = [float(b["t"]) - float(a["t"]) for a, b in zip(rec, rec[1:])]
assert all(abs(d - 0.005) < 2.1e-5 for d in dt), f"sample spacing {min(dt)} to {max(dt)} s"
PY

check "fit the recorded session" "$gyrocal" fit --procedure ferraris --log recorded.csv --out recorded.json
check "fit the simulator's file" "$gyrocal" fit --procedure ferraris --log simulated.csv --out simulated.json
check "the chain's calibration is the file's" python3 - recorded.json simulated.json << 'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for i in range(3):
    sd = b["fit"]["bias_sd_dps"][i]
    assert abs(a["bias_dps"][i] - b["bias_dps"][i]) < 2 * sd, f"b[{i}]: {a['bias_dps'][i]} vs {b['bias_dps'][i]}"
    for j in range(3):
        sd = b["fit"]["K_sd"][i][j]
        assert abs(a["K"][i][j] - b["K"][i][j]) < 0.1 * sd, f"K[{i}][{j}]: {a['K'][i][j]} vs {b['K'][i][j]}"
PY

# The same chain walked through by gyrocal guide, which fits the session at its end.
start_board "$elf_default" simulated.csv guide
check "guide the sketch on simavr" "$gyrocal" guide --procedure ferraris --port "$port" --baud 500000 --out guided.csv
check "every step accepted, none asked again" bash -c "! grep -q warning: last-out.txt && grep -q 'the last step' last-out.txt"
check "the guide's calibration is the file's" python3 - guided-model.json simulated.json << 'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:])
for i in range(3):
    assert abs(a["bias_dps"][i] - b["bias_dps"][i]) < 2 * b["fit"]["bias_sd_dps"][i], f"b[{i}]"
    for j in range(3):
        assert abs(a["K"][i][j] - b["K"][i][j]) < 0.2 * b["fit"]["K_sd"][i][j], f"K[{i}][{j}]"
PY

# The same sketch on an MPU-9250: told by WHO_AM_I, its DLPF's bandwidth and temperature formula.
start_board "$elf_default" simulated.csv mpu9250 mpu9250
check "record the sketch on an MPU-9250" "$gyrocal" record --port "$port" --baud 500000 --out mpu9250.csv --seconds 5
check "the header names the MPU-9250 and its temperature" \
  grep -q "^# declared: sensor=MPU-9250 who_am_i=0x71 .* dlpf_hz=184 .* temp_lsb_per_c=333.87 temp_offset_c=21" mpu9250.csv
check_csv "its temperature decoded by its formula" mpu9250.csv "abs(rows[0]['temp'] - 26.5) < 0.01 and len(rows) > 990"

# 1 kHz of 45-character lines over 115200 baud (11520 characters/s): the sketch skips the samples
# it cannot send, and record counts them from the sequence numbers.
start_board "$elf_overrun" simulated.csv overrun
check "record the overrun sketch for 10 s" "$gyrocal" record --port "$port" --baud 115200 --out overrun.csv --seconds 10
check "its header says 1 kHz" grep -q "odr_hz=1000 " overrun.csv
check "every lost sample counted" python3 - overrun.csv << 'PY'
import re, sys
text = open(sys.argv[1]).read()
m = re.search(r"^# complete: (\d+) samples, (\d+) dropped", text, re.M)
assert m, "no complete line"
samples, dropped = int(m.group(1)), int(m.group(2))
# 10 s at 1 kHz: every data-ready interrupt is a sample received or a sample counted as dropped
assert dropped > 5000 and abs(samples + dropped - 10000) <= 5, f"{samples} received + {dropped} dropped"
PY

echo "arduino_stream: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
