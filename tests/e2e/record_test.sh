#!/usr/bin/env bash
# End-to-end test of gyrocal record without hardware: devices on pseudo-terminals and a FIFO
# (tests/support/serial_device.py) send each line format; the log is written as it arrives and
# read back; SIGTERM, the device gone and a full disk (a file-size limit) keep what was received,
# marked partial; every refusal leaves no file behind.
#   tests/e2e/record_test.sh GYROCAL REAL_DIR (tests/data/mpu6050-hand)
set -u
harness="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)/harness.sh"
device="$(cd "$(dirname "${BASH_SOURCE[0]}")/../support" && pwd)/serial_device.py"
gyrocal="$1"
real="$(cd "$2" && pwd)"
dir=$(mktemp -d)
devices=()
trap 'kill "${devices[@]}" 2> /dev/null; rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"
need_pty record_end_to_end

# gyrocal's own stream: a banner, the header, 400 samples at 200 Hz with 3 lost and one corrupt line.
python3 - > stream.txt << 'PY'
print("gyrocal_stream 1.0 starting")
print("# gyrocal-stream/1 sensor=MPU-6050 fs_dps=250 dlpf_hz=188 lsb_per_dps=131 lsb_per_g=16384 odr_hz=200 temp_lsb_per_c=340 temp_offset_c=36.53")
seq = 0
for k in range(400):
    if k == 100:
        seq += 3
    print(f"{5000 * seq + 123},{seq},{131 * (k % 5) - 65},262,-13,16,-8,16384,-1200")
    if k == 200:
        print("12,garbage,,3")
    seq += 1
PY
start_device stream.txt 0.0005
check "record the gyrocal stream" "$gyrocal" record --port "$port" --out stream.csv
check "it ends with the device and says so" grep -q "ended by the device" last-out.txt
check "the dropped samples by sequence number" grep -q "3 dropped" last-out.txt
check "banner and corrupt lines counted" grep -q "1 banner lines, 1 corrupt lines" last-out.txt
check "the log is marked partial" bash -c "tail -n 1 stream.csv | grep -q '^# partial: 400 samples, 3 dropped'"
check "the device's declarations in the header" grep -q "^# declared: sensor=MPU-6050" stream.csv
check_csv "counts scaled by the stream's header, t from the device" stream.csv \
  "len(rows) == 400 and rows[0]['gx'] == -65 / 131 and abs(rows[0]['az'] - 9.80665) < 1e-12 and abs(rows[0]['temp'] - (-1200 / 340 + 36.53)) < 1e-9 and abs(rows[-1]['t'] - 2.01) < 1e-9"
check "the log reads back" "$gyrocal" stats --log stream.csv

# --seconds: the length by the samples' time, then complete.
start_device stream.txt 0.0005
check "record one second" "$gyrocal" record --port "$port" --out one.csv --seconds 1
check "one second is complete" bash -c "tail -n 1 one.csv | grep -q '^# complete: 197 samples, 3 dropped'"
check_csv "the samples before 1 s of the device's time" one.csv "len(rows) == 197 and rows[-1]['t'] < 1"

# A sketch that waits for a key (tomisuarez2's): --send wakes it; it declares Fs, which times the
# samples; it sends them faster than it declared, which is said.
python3 - > tomi.txt << 'PY'
print("Initializing MPU...")
print("Fs: 100")
print("Getting raw data...")
for k in range(300):
    print(f"{-120 + k % 3},40,16500,{-440 + k % 7},130,-20")
PY
start_device tomi.txt 0.001 --wait-for-key
check "record with --send" "$gyrocal" record --port "$port" --out tomi.csv --send '\n' --lsb-per-dps 131 --accel-lsb-per-g 16384
check "t counted at the declared rate" grep -q "the declared rate" last-out.txt
check "a declared rate the samples do not keep is said" grep -q "not the 100 Hz that t counts" last-err.txt
check_csv "the counts in their order" tomi.csv "len(rows) == 300 and rows[0]['gx'] == -440 / 131 and abs(rows[1]['t'] - 0.01) < 1e-12"

# The real MPU-6050 session, sent again as the sketch that recorded it sent it (banners, Fs: 100,
# then ax,ay,az,gx,gy,gz in counts): recorded, it calibrates as the file does.
python3 - "$real/multipos_calibration.csv" > real-sketch.txt << 'PY'
import csv, sys
print("Initializing MPU...")
print("MPU6050 connection successful")
print("Fs: 100")
print("Getting raw data...")
for r in csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#")):
    a = [round(float(r[k]) / 9.80665 * 16384) for k in ("ax", "ay", "az")]
    g = [round(float(r[k]) * 131) for k in ("gx", "gy", "gz")]
    print(",".join(str(v) for v in a + g))
PY
start_device real-sketch.txt 0.0001
check "record the real session's sketch" "$gyrocal" record --port "$port" --out real-rec.csv --lsb-per-dps 131 --accel-lsb-per-g 16384
check "fit the recording" "$gyrocal" fit --procedure multi-position --log real-rec.csv --out real-rec.json
check "fit the file" "$gyrocal" fit --procedure multi-position --log "$real/multipos_calibration.csv" --out real-file.json
check "the same calibration from the port as from the file" python3 -c "
import json
a, b = json.load(open('real-rec.json')), json.load(open('real-file.json'))
db = max(abs(x - y) for x, y in zip(a['bias_dps'], b['bias_dps']))
dk = max(abs(x - y) for ra, rb in zip(a['K'], b['K']) for x, y in zip(ra, rb))
assert db < 1e-4 and dk < 1e-5, (db, dk)"

# SIGTERM keeps what was received, marked partial, and exits 0.
python3 -c "
for k in range(2500): print(f'AccelX:0.1,AccelY:-0.2,AccelZ:9.8, GyroX:0.01,GyroY:-0.02,GyroZ:{k % 5 / 100}')" > ada.txt
start_device ada.txt 0.002
"$gyrocal" record --port "$port" --out ada.csv > ada.out 2> ada.err &
pid=$!
sleep 2
kill -TERM $pid
wait $pid
status=$?
check "SIGTERM: exit 0" test $status -eq 0
check "SIGTERM: the log is kept and marked" bash -c "tail -n 1 ada.csv | grep -q '^# partial: .* ended by signal 15'"
check_csv "SIGTERM: every sample kept before it is whole" ada.csv "len(rows) > 100 and abs(rows[0]['gx'] - 0.01 * 180 / math.pi) < 1e-9"

# A FIFO (not a terminal), in SparkFun's bracketed lines, to its end.
mkfifo sf.fifo
( printf 'ICM-20948 Example1_Basics\n'
  for k in $(seq 1 50); do printf 'Scaled. Acc (mg) [ 00012.50, -00500.00, 01000.00 ], Gyr (DPS) [ 0000%d.50, -00002.00, 00000.25 ], Tmp (C) [ 00025.75 ]\n' $((k % 10)); done ) > sf.fifo &
check "record a FIFO of SparkFun lines" "$gyrocal" record --port sf.fifo --out sf.csv --rate-hz 50
check_csv "SparkFun's units" sf.csv "len(rows) == 50 and rows[0]['gx'] == 1.5 and abs(rows[0]['ay'] + 0.5 * 9.80665) < 1e-12 and rows[0]['temp'] == 25.75 and rows[-1]['t'] == 49 / 50"

# Sequence numbers at the top of 64 bits, a restart to 0, one lost, and lines whose number is no
# counter (negative, past 64 bits): corrupt, not a sample or a drop count.
mkfifo seq.fifo
( printf '# gyrocal-stream/1 lsb_per_dps=131 lsb_per_g=16384\n'
  printf '%s\n' 0,9223372036854775806,0,0,0,0,0,16384,0 1000,9223372036854775807,0,0,0,0,0,16384,0 \
    2000,0,0,0,0,0,0,16384,0 3000,1,0,0,0,0,0,16384,0 4000,-3,0,0,0,0,0,16384,0 \
    5000,9223372036854775808,0,0,0,0,0,16384,0 6000,3,0,0,0,0,0,16384,0 ) > seq.fifo &
check "record sequence numbers at the top of 64 bits" "$gyrocal" record --port seq.fifo --out seq.csv
check "one dropped, one restart" grep -q "1 dropped (by sequence number), 1 restarts" last-out.txt
check "the two numbers that are no counter are corrupt lines" grep -q ", 2 corrupt lines" last-out.txt
check_csv "five samples" seq.csv "len(rows) == 5"

# A full disk (a file-size limit of 8 KiB): what fitted is kept, the run fails and says so.
start_device stream.txt 0.0002
expect_fail "a full disk fails the run" 1 "what was received before is kept" bash -c "ulimit -f 16; exec \"$gyrocal\" record --port \"$port\" --out full.csv"
cp err.txt full.err
check "a full disk: the summary says what the log holds" grep -q "the log holds the first" full.err
check_csv "a full disk: the lines kept are whole" full.csv "len(rows) > 50 and all(len(r) == 8 for r in rows)"
check "a full disk: the file ends with its line" python3 -c "import sys; sys.exit(open('full.csv', 'rb').read()[-1:] != b'\\n')"

# Linux IIO: a fake sysfs folder (the kernel's layout: s16 channels by index, the s64 timestamp
# at its own alignment) and a FIFO for /dev/iio:device0; the temperature channel is off and is
# switched on, the buffer started and stopped again.
python3 - << 'PY'
import math, os, struct
d = "iio:device0"
os.makedirs(d + "/scan_elements")
os.makedirs(d + "/buffer")
def put(name, text):
    open(os.path.join(d, name), "w").write(text + "\n")
chans = ["anglvel_x", "anglvel_y", "anglvel_z", "accel_x", "accel_y", "accel_z", "temp"]
for i, c in enumerate(chans):
    put("scan_elements/in_%s_en" % c, "0" if c == "temp" else "1")
    put("scan_elements/in_%s_index" % c, str(i))
    put("scan_elements/in_%s_type" % c, "le:s16/16>>0")
put("scan_elements/in_timestamp_en", "1")
put("scan_elements/in_timestamp_index", "7")
put("scan_elements/in_timestamp_type", "le:s64/64>>0")
put("in_anglvel_scale", repr(math.pi / 180 / 131))
put("in_accel_scale", repr(9.80665 / 16384))
put("in_temp_scale", repr(1000 / 340))
put("in_temp_offset", "12420")
put("buffer/enable", "0")
os.mkfifo("iio.fifo")
PY
python3 - << 'PY' &
import struct
with open("iio.fifo", "wb") as f:
    for k in range(500):
        f.write(struct.pack("<7h2xq", 131 * (k % 3), -262, 13, 0, 0, 16384, 340, 1000000000 + 2000000 * k))
PY
check "record an IIO buffer" "$gyrocal" record --iio iio:device0 --iio-node iio.fifo --out iio.csv
check "the IIO layout is said" grep -q "in_timestamp le:s64/64>>0 at byte 16; 24 bytes a scan" iio.csv
check_csv "IIO: scale and offset as the ABI has them, t from the timestamp" iio.csv \
  "len(rows) == 500 and abs(rows[1]['gx'] - 1) < 1e-12 and abs(rows[0]['gy'] + 2) < 1e-12 and abs(rows[0]['az'] - 9.80665) < 1e-12 and abs(rows[0]['temp'] - (340 + 12420) / 340) < 1e-9 and abs(rows[-1]['t'] - 0.998) < 1e-9"
check "the temperature channel was switched on" grep -qx 1 iio:device0/scan_elements/in_temp_en
check "the buffer stopped again" grep -qx 0 iio:device0/buffer/enable
mkdir not-iio
expect_fail "a folder that is no IIO device" 1 "no scan_elements" "$gyrocal" record --iio not-iio --iio-node iio.fifo --out x.csv
expect_fail "--port and --iio" 2 "excludes" "$gyrocal" record --port /dev/null --iio not-iio --out x.csv

# Refusals: an existing log (left as it was), counts without their scales, no port, only banners.
echo "mine" > taken.csv
start_device stream.txt
expect_fail "an existing --out" 2 "never replaces a file" "$gyrocal" record --port "$port" --out taken.csv
check "the existing file is untouched" grep -qx mine taken.csv
printf 'a/g:\t1\t2\t3\t4\t5\t6\n' > i2c.txt
start_device i2c.txt
expect_fail "counts without --lsb-per-dps" 2 "--lsb-per-dps" "$gyrocal" record --port "$port" --out i2c.csv
check "no log after a refusal" test ! -e i2c.csv
expect_fail "a port that is not there" 1 "cannot open the port" "$gyrocal" record --port /dev/no-such-port --out x.csv
printf 'hello\n1,2,3,4,5,6,7\n' > banner.txt
start_device banner.txt
expect_fail "only banners" 1 "no sample arrived" "$gyrocal" record --port "$port" --out banner.csv
check "the lines of numbers without names are said" grep -q "1 lines of numbers without --columns" last-err.txt
check "and how to ask gyrocal's sketch for its header again" grep -q "on --send h" last-err.txt
check "no log without a sample" test ! -e banner.csv
expect_fail "an unknown format" 2 "line format" "$gyrocal" record --port "$port" --format nmea --out x.csv
expect_fail "an unknown baud rate" 2 "--baud" "$gyrocal" record --port "$port" --baud 12345 --out x.csv

echo "record: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
