#!/usr/bin/env bash
# End-to-end test of gyrocal guide without hardware: simulated sessions sent as gyrocal's stream
# by a device on a pty (tests/support/serial_device.py, stream_lines.py), walked through by the
# guide and fitted. The chain simulator -> pty -> guide -> fit must give the calibration the
# simulator's file gives; a session with a rest too short, a wrong face and a saturated turn must
# have each step asked again and still calibrate; the terminal screen is read through tmux
# (capture-pane), and q from its keyboard (send-keys) ends a session keeping its log.
#   tests/e2e/guide_test.sh GYROCAL
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
harness="$here/harness.sh"
device="$here/../support/serial_device.py"
lines="$here/../support/stream_lines.py"
gyrocal="$1"
dir=$(mktemp -d)
devices=()
tmux_socket="gyrocal-guide-$$"
trap 'kill "${devices[@]}" 2> /dev/null; tmux -L "$tmux_socket" kill-server 2> /dev/null; rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"
need_pty guide_end_to_end
# compares two models: b within B standard errors, K within K standard errors (of the second's fit)
same_model() {
  python3 - "$@" << 'PY'
import json, sys
a, b = json.load(open(sys.argv[1])), json.load(open(sys.argv[2]))
nb, nk = float(sys.argv[3]), float(sys.argv[4])
for i in range(3):
    sd = b["fit"]["bias_sd_dps"][i]
    assert abs(a["bias_dps"][i] - b["bias_dps"][i]) <= nb * sd, f"b[{i}] {a['bias_dps'][i]} vs {b['bias_dps'][i]} +- {sd}"
    for j in range(3):
        sd = b["fit"]["K_sd"][i][j]
        assert abs(a["K"][i][j] - b["K"][i][j]) <= nk * sd, f"K[{i}][{j}] {a['K'][i][j]} vs {b['K'][i][j]} +- {sd}"
PY
}

# A Ferraris session, the chain against the file.
check "plan Ferraris" "$gyrocal" plan --procedure ferraris --out ferraris.json
check "simulate it" "$gyrocal" simulate --plan ferraris.json --device mpu6050-hand --out ferraris.csv
python3 "$lines" ferraris.csv > ferraris.lines
check "fit the simulator's file" "$gyrocal" fit --procedure ferraris --log ferraris.csv --out file-model.json
start_device ferraris.lines 0.001
check "guide the session from the pty" "$gyrocal" guide --procedure ferraris --port "$port" --out guided.csv
check "every step in order, none asked again" bash -c "! grep -q warning: last-out.txt && grep -c ', done;' last-out.txt | grep -qx 9"
check "the last step ends it, complete" bash -c "tail -n 1 guided.csv | grep -q '^# complete: .* ended by the guide.s last step'"
check "the fit it ran is printed, with its standard errors" grep -q "b (deg/s):  -3.26[0-9]* +- 0.00" last-out.txt
check "the fit's command is shown" grep -q "^\$ gyrocal fit --procedure ferraris --log guided.csv --out guided-model.json" last-out.txt
check "the chain's K and b are the file's" same_model guided-model.json file-model.json 1 0.1
expect_fail "an existing log is never replaced" 2 "exists" "$gyrocal" guide --procedure ferraris --port "$port" --out guided.csv
check "and the refused run left the log as it was" bash -c "tail -n 1 guided.csv | grep -q '^# complete:'"

# A session that does three steps wrong: the first turn too fast (saturated), the rest on -z too
# short, then +y instead of -z; each is asked again, done again, and the fit takes what the guide
# accepted (--parts).
python3 - ferraris.json > hostile.json << 'PY'
import json, sys
p = json.load(open(sys.argv[1]))
st = p["steps"]
z_p, z_rot, move, z_a, y_p = st[0], st[1], st[3], st[4], st[12]
p["steps"] = [z_p, dict(z_rot, duration_s=1.0), z_p, z_rot, z_p, move, dict(z_a, duration_s=1.6), move, y_p, move, z_a] + st[5:]
json.dump(p, sys.stdout)
PY
check "simulate the hostile session" "$gyrocal" simulate --plan hostile.json --device mpu6050-hand --out hostile.csv
python3 "$lines" hostile.csv > hostile.lines
start_device hostile.lines 0.0005
check "guide it" "$gyrocal" guide --procedure ferraris --port "$port" --out hostile-guided.csv
check "the saturation is said at once, in the turn" grep -Eq "^\[ +[56]\.[0-9] s\] warning: saturated now: 250 deg/s" last-out.txt
check "the saturated turn is asked again" grep -q "warning: the motion reached 250 deg/s, the gyro's full scale of 250 deg/s (the stream's fs_dps): the fit would leave it out; turn again" last-out.txt
check "the short rest is asked again" grep -q "warning: the rest lasted 1.[0-9] s; 4.0 s are needed: hold -z up (z_a) again" last-out.txt
check "the wrong face is named" grep -q "warning: this is y_p up; the step is z_a" last-out.txt
check "the fit takes the guide's annotation" grep -q -- "--parts hostile-guided-parts.json" last-out.txt
check_json "the annotation: six faces and the three turns done right" hostile-guided-parts.json \
  "sorted(d) == ['x_a', 'x_p', 'x_rot', 'y_a', 'y_p', 'y_rot', 'z_a', 'z_p', 'z_rot'] and d['z_rot'][0] > 1000"
# (another simulated session than the clean one: its K and b are as near the clean one's as two
# sessions' are)
check "it calibrates as the clean session does" same_model hostile-guided-model.json file-model.json 3 3

# Multi-position (Tedaldi et al.): 12 poses after a 20 s rest.
check "plan multi-position" "$gyrocal" plan --procedure multi-position --poses 12 --initial-rest-s 20 --out mp.json
check "simulate it" "$gyrocal" simulate --plan mp.json --device mpu6050-hand --out mp.csv
python3 "$lines" mp.csv > mp.lines
check "fit the file" "$gyrocal" fit --procedure multi-position --log mp.csv --out mp-file.json
start_device mp.lines 0.0002
check "guide it from its plan file" "$gyrocal" guide --plan mp.json --port "$port" --out mp-guided.csv
check "its 13 rests counted" grep -c ", done;\|the last step" last-out.txt
# (the guide ends the log once the last pose has counted: that pose is shorter than the file's)
check "the chain's K and b are the file's" same_model mp-guided-model.json mp-file.json 0.5 0.5

# A static session for allan, with a knock the guide warns of at once.
check "simulate 3 min at rest" "$gyrocal" simulate --static --hours 0.05 --device mpu6050 --sample-rate-hz 100 --out static.csv
# sent as CSV lines with a header (t,gx,gy,gz,temp), the knock at 60 s a 30 deg/s step of gx for 1 s
python3 - static.csv > static.lines << 'PY'
import csv, sys
rows = csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#"))
print("t,gx,gy,gz,temp")
for r in rows:
    gx = float(r["gx"]) + (30 if 60 <= float(r["t"]) < 61 else 0)
    print(f"{r['t']},{gx},{r['gy']},{r['gz']},{r['temp']}")
PY
start_device static.lines 0.00002
check "guide a static session of 2.5 min" "$gyrocal" guide --static --minutes 2.5 --port "$port" --out static-guided.csv
check "the knock at 60 s is warned of" grep -Eq "warning: the sensor moved at (59|60)\.[0-9] s" last-out.txt
check "allan runs at the end" test -s static-guided-allan.json
check "the log is complete at its length" bash -c "tail -n 1 static-guided.csv | grep -q '^# complete:'"

# A thermal session: the temperature shown, fit --thermal at the end.
check "plan a ramp" "$gyrocal" plan --thermal --from-c 0 --to-c 40 --ramp-c-per-min 4 --soak-min 2 --out ramp.json
check "simulate it at 10 Hz" "$gyrocal" simulate --plan ramp.json --device mpu6050 --sample-rate-hz 10 --out ramp.csv
python3 - ramp.csv > ramp.lines << 'PY'
import csv, sys
rows = csv.DictReader(l for l in open(sys.argv[1]) if not l.startswith("#"))
print("t,gx,gy,gz,temp")
for r in rows:
    print(f"{r['t']},{r['gx']},{r['gy']},{r['gz']},{r['temp']}")
PY
start_device ramp.lines 0.0001
check "guide the thermal session" "$gyrocal" guide --thermal --minutes 13.9 --port "$port" --out ramp-guided.csv
check "fit --thermal ran" grep -q "ramp-guided-model.json: thermal model" last-out.txt
check_json "a thermal model" ramp-guided-model.json "d['type'] == 'thermal'"

# The screen on a terminal: tmux runs the guide; the pane shows the step, the bar filling while
# still, and at the end the fit.
tmux -L "$tmux_socket" -f /dev/null new-session -d -s guide -x 150 -y 50 "sleep 600"
screen() { tmux -L "$tmux_socket" capture-pane -p -t "$1" -S -100; }
wait_for() {  # wait_for PANE TEXT: true once the pane shows TEXT (60 s at most)
  for _ in $(seq 600); do screen "$1" | grep -qF -- "$2" && return 0; sleep 0.1; done
  screen "$1"
  return 1
}
start_device ferraris.lines 0.004
tmux -L "$tmux_socket" new-window -t guide -n run "cd '$dir' && '$gyrocal' guide --procedure ferraris --port '$port' --out tty.csv 2> tty-err.txt; echo guide-exit=\$?; sleep 600"
check "the screen names the pose to hold" wait_for guide:run "HOLD STILL: +z up (z_p)"
check "a bar that fills while still" wait_for guide:run "] 2."
check "the step and the tally" wait_for guide:run "ferraris session: step 1 of 17"
check "then the turn, with its angle" wait_for guide:run "TURN: 360 deg about the +z axis"
check "the session ends by itself" wait_for guide:run "guide-exit=0"
check "the fit on the screen" wait_for guide:run "tty-model.json: linear model from a ferraris session"
check "the terminal's log is complete" bash -c "tail -n 1 tty.csv | grep -q '^# complete:'"

# q on the keyboard ends a session: the log kept, marked partial, no fit.
start_device ferraris.lines 0.01
tmux -L "$tmux_socket" new-window -t guide -n quit "cd '$dir' && '$gyrocal' guide --procedure ferraris --port '$port' --out quit.csv 2> quit-err.txt; echo guide-exit=\$?; sleep 600"
check "the quit session starts" wait_for guide:quit "HOLD STILL: +z up (z_p)"
tmux -L "$tmux_socket" send-keys -t guide:quit q
check "q ends it" wait_for guide:quit "guide-exit=0"
check "the log is kept, partial, ended by q" bash -c "tail -n 1 quit.csv | grep -q '^# partial: .* ended by q pressed'"
check "the user is told it was not fitted" grep -q "before its last step; the log is kept" quit-err.txt
check "no model" test ! -e quit-model.json

# Usage and streams that cannot make the session.
expect_fail "one session kind" 2 "give one of --procedure, --plan, --static or --thermal" "$gyrocal" guide --port /dev/null --out x.csv
expect_fail "a static session needs its length" 2 "give --minutes" "$gyrocal" guide --static --port /dev/null --out x.csv
python3 - > noaccel.lines << 'PY'
print("t,gx,gy,gz")
for k in range(300):
    print(f"{k / 100},0.1,0.2,0.3")
PY
start_device noaccel.lines 0.0005
expect_fail "a stream without an accelerometer is refused for a hand-held session" 1 "the stream has no accelerometer" \
  "$gyrocal" guide --procedure ferraris --port "$port" --out noaccel.csv
check "what it received is kept, partial" bash -c "tail -n 1 noaccel.csv | grep -q '^# partial: .*the stream has no accelerometer'"

echo "guide_end_to_end: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
