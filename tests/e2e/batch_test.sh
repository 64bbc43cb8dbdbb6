#!/usr/bin/env bash
# gyrocal batch, a production line: simulated units (every 5th with its x scale 6 % off) and the
# real MPU-6050 recording, judged against a spec, into SQLite and into a real PostgreSQL server
# started here; the confusion table against the simulator's truth; reruns that skip what is done,
# a changed log that gives a new run, a batch killed by SIGKILL and rerun, two batches at once on
# one database, shards fanned out by GNU parallel, and the yield page.
#   tests/e2e/batch_test.sh GYROCAL REAL_DATA_DIR [UNITS]   (UNITS: a multiple of 5, 30 by default)
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
harness="$here/harness.sh"
gyrocal="$1"
real="$2"
n=${3:-30}                       # simulated units, every 5th defective
d=$((n / 5)) logs=$((n + 2))     # + the real recording and a broken log
pass=$((n - d + 1)) fail=$((d + 1))
dir=$(mktemp -d)
pg=""
trap '[[ -n $pg ]] && "$here/../support/pg_server.sh" stop "$pg"; rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"

check "plan the multi-position session" "$gyrocal" plan --procedure multi-position --out mp.json
check "simulate a line of $n units" python3 "$here/../support/line_units.py" "$gyrocal" mp.json logs "$n" --defect-every 5
# the real recording, its serial in a comment at the top
{ echo "# serial: REAL0001"; cat "$real/multipos_calibration.csv"; } > logs/unit-REAL0001.csv
printf 't,gx,gy,gz\n0,1,2\n' > logs/unit-BAD0001.csv   # a broken log
cat > line.json << 'JSON'
{
  "format": "gyrocal.batch/1",
  "name": "test line",
  "procedure": "multi-position",
  "serial": {"from": "file-name", "pattern": "unit-([A-Z0-9]+)\\.csv"},
  "outputs": {"model": true, "c_header": "f32", "px4": true, "ardupilot": true, "report": true},
  "limits": [
    {"figure": "gyro_bias_dps", "max": 5},
    {"figure": "gyro_scale_error_percent", "max": 3},
    {"figure": "gyro_cross_axis_percent", "max": 2},
    {"figure": "accel_bias_mps2", "max": 1.5},
    {"figure": "accel_scale_error_percent", "max": 3},
    {"figure": "gyro_noise_density_dps_per_rthz", "max": 0.05},
    {"figure": "gravity_residual_rms_mps2", "max": 0.05}
  ]
}
JSON
check "a batch into SQLite on 2 jobs" "$gyrocal" batch --spec line.json --logs 'logs/unit-*.csv' --db line.sqlite --out-dir units --jobs 2
check "the totals" grep -q "$logs logs, $logs in shard 1/1; $logs calibrated ($pass pass, $fail fail, 0 already there)" last-out.txt
check "the broken log fails with its reason, the batch goes on" grep -q "BAD0001: FAIL: .*unit-BAD0001.csv" last-out.txt
check "the real recording passes, its serial from the file name" grep -q "^REAL0001: pass" last-out.txt
check "the confusion table: every defect caught, no good unit failed" python3 - "$n" << 'PY'
import csv, sqlite3, sys
n = int(sys.argv[1])
truth = {r["serial"]: r["defect"] == "1" for r in csv.DictReader(open("logs/truth.csv"))}
db = sqlite3.connect("line.sqlite")
got = dict(db.execute("SELECT serial, verdict FROM runs WHERE serial LIKE 'U%'"))
table = {(d, v): 0 for d in (True, False) for v in ("pass", "fail")}
for s, d in truth.items():
    table[(d, got[s])] += 1
print("defective: %d failed, %d passed; good: %d failed, %d passed" % (table[(True, "fail")], table[(True, "pass")], table[(False, "fail")], table[(False, "pass")]))
assert table == {(True, "fail"): n // 5, (True, "pass"): 0, (False, "fail"): 0, (False, "pass"): n - n // 5}, table
reasons = [r for (r,) in db.execute("SELECT reason FROM runs WHERE serial LIKE 'U%' AND verdict = 'fail'")]
assert all(r.startswith("gyro_scale_error_percent 6.") for r in reasons), reasons
PY
check "every unit's folder is whole: model, header, PX4, ArduPilot, report, record" python3 - "$logs" << 'PY'
import glob, json, os, sys
dirs = glob.glob("units/*/*/")
assert len(dirs) == int(sys.argv[1]), len(dirs)
assert os.listdir(glob.glob("units/BAD0001/*/")[0]) == ["unit.json"]  # a broken log: its record alone
for d in dirs:
    serial = d.split("/")[1]
    if serial == "BAD0001":
        continue
    files = sorted(os.listdir(d))
    assert files == sorted([f"{serial}-model.json", f"{serial}.h", f"{serial}.params", f"{serial}.parm", f"{serial}-report.html", "unit.json"]), (d, files)
    rec = json.load(open(d + "unit.json"))
    assert rec["serial"] == serial and rec["verdict"] in ("pass", "fail") and len(rec["limits"]) == 7
assert os.listdir("units/.gyrocal-staging") == []
PY
check "the database: parameters with standard errors, verdicts with margins, inputs and outputs by SHA-256" python3 - << 'PY'
import hashlib, json, sqlite3
db = sqlite3.connect("line.sqlite")
assert db.execute("SELECT value FROM schema_info WHERE key = 'schema'").fetchone() == ("gyrocal.results/1",)
run, sha, model = db.execute("SELECT run_id, input_sha256, model_json FROM runs WHERE serial = 'REAL0001'").fetchone()
assert sha == hashlib.sha256(open("logs/unit-REAL0001.csv", "rb").read()).hexdigest()
m = json.loads(model)
b, se = db.execute("SELECT value, standard_error FROM parameters WHERE run_id = ? AND name = 'gyro_bias_x_dps'", (run,)).fetchone()
assert b == m["bias_dps"][0] and se == m["fit"]["bias_sd_dps"][0], (b, se, m["fit"])
v = db.execute("SELECT value, max_value, margin, pass FROM verdicts WHERE run_id = ? AND figure = 'gyro_bias_dps'", (run,)).fetchone()
assert abs(v[0] - max(abs(x) for x in m["bias_dps"])) < 1e-12 and v[1] == 5 and abs(v[2] - (5 - v[0])) < 1e-12 and v[3] == 1, v
for kind, path, digest in db.execute("SELECT kind, path, sha256 FROM outputs WHERE run_id = ?", (run,)):
    assert hashlib.sha256(open(path, "rb").read()).hexdigest() == digest, path
assert db.execute("SELECT count(*) FROM outputs WHERE run_id = ?", (run,)).fetchone()[0] == 5
PY
check "the unit's C header compiles and passes its self-test" bash -c '
h=$(ls units/REAL0001/*/REAL0001.h)
printf "#include \"%s\"\n#include <stdio.h>\nint main(void) { return gyrocal_self_test() == 0 ? 0 : 1; }\n" "$h" > st.c
cc -std=c99 -Wall -Werror -o st st.c -lm && ./st'
check "the unit's page shows the verdict" bash -c "grep -q 'data-table=\"verdict\"' units/U00005/*/U00005-report.html && grep -q 'Verdict: FAIL. gyro_scale_error_percent' units/U00005/*/U00005-report.html"

# Rerun: nothing to do. A changed log: a new run and a new folder, the old kept.
check "a rerun skips every unit" "$gyrocal" batch --spec line.json --logs 'logs/unit-*.csv' --db line.sqlite --out-dir units --jobs 2
check "$logs skipped as done" grep -q "0 calibrated .* $logs skipped as done" last-out.txt
echo "# retested" >> logs/unit-U00003.csv
check "a changed log" "$gyrocal" batch --spec line.json --logs 'logs/unit-*.csv' --db line.sqlite --out-dir units
check "is one new run" grep -q "1 calibrated (1 pass, 0 fail, 0 already there), $((logs - 1)) skipped" last-out.txt
check "beside the old one, in a folder of its own" python3 -c "
import glob, sqlite3
db = sqlite3.connect('line.sqlite')
assert db.execute(\"SELECT count(*) FROM runs WHERE serial = 'U00003'\").fetchone()[0] == 2
assert len(glob.glob('units/U00003/*/U00003-model.json')) == 2"

# SIGKILL in the middle, then the rerun does only what is missing; each unit once, none half-written.
mkdir killed killed-logs
ls logs/unit-U*.csv | head -n $((n - 1)) | xargs -I{} cp {} killed-logs/
k=$((n - 1))
check "a batch killed by SIGKILL" bash -c "
'$gyrocal' batch --spec line.json --logs 'killed-logs/*.csv' --db killed.sqlite --out-dir killed --jobs 2 > kill-err.txt 2>&1 &
pid=\$!
for _ in \$(seq 600); do n=\$(grep -c ': pass\|: FAIL' kill-err.txt); [[ \$n -ge 4 ]] && break; sleep 0.05; done
kill -KILL \$pid; wait \$pid; [[ \$? -eq 137 ]]"
check "it had done part of the line" python3 -c "
import sqlite3; n = sqlite3.connect('killed.sqlite').execute('SELECT count(*) FROM runs').fetchone()[0]
assert 4 <= n < $k, n"
check "the rerun finishes it" "$gyrocal" batch --spec line.json --logs 'killed-logs/*.csv' --db killed.sqlite --out-dir killed --jobs 2
check "every unit once, every folder whole, no staging left" python3 - "$k" << 'PY'
import glob, os, sqlite3, sys
k = int(sys.argv[1])
db = sqlite3.connect("killed.sqlite")
assert db.execute("SELECT count(*), count(DISTINCT serial) FROM runs").fetchone() == (k, k)
assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
for d in glob.glob("killed/*/*/"):
    assert len(os.listdir(d)) == 6, d
assert len(glob.glob("killed/*/*/")) == k
assert os.listdir("killed/.gyrocal-staging") == []
PY

# Two batches at once on one SQLite file: nothing lost, nothing twice.
check "two batches at once on SQLite" bash -c "
'$gyrocal' batch --spec line.json --logs 'logs/unit-U*.csv' --db two.sqlite --out-dir two --quiet 2> two-a.txt & a=\$!
'$gyrocal' batch --spec line.json --logs 'logs/unit-U*.csv' --db two.sqlite --out-dir two --quiet 2> two-b.txt & b=\$!
wait \$a && wait \$b"
check "each unit once" python3 -c "
import sqlite3; db = sqlite3.connect('two.sqlite')
assert db.execute('SELECT count(*), count(DISTINCT serial) FROM runs').fetchone() == ($n, $n)"

# Shards: GNU parallel runs the four shares; together they are the line, each unit once.
if command -v parallel > /dev/null; then
  check "four shards by GNU parallel" parallel --halt now,fail=1 "'$gyrocal'" batch --spec line.json --logs "'logs/unit-*.csv'" \
    --db shards.sqlite --out-dir shards --shard {}/4 --quiet ::: 1 2 3 4
  check "the shards are the whole line, each unit once" python3 -c "
import sqlite3; db = sqlite3.connect('shards.sqlite')
assert db.execute('SELECT count(*), count(DISTINCT input_sha256) FROM runs').fetchone() == ($logs, $logs)"
else
  check "GNU parallel (scripts/install-deps installs parallel)" false
fi
# the rows of a query on a SQLite file, comma-separated (Python's sqlite3: no sqlite3 program needed)
cat > rows.py << 'PY'
import sqlite3, sys
for row in sqlite3.connect(sys.argv[1]).execute(sys.argv[2]):
    print(",".join(str(v) for v in row))
PY
check "a shard is the same share every time" bash -c "
'$gyrocal' batch --spec line.json --logs 'logs/unit-*.csv' --db s1.sqlite --shard 2/4 --quiet 2> s1.txt &&
'$gyrocal' batch --spec line.json --logs 'logs/unit-*.csv' --db s2.sqlite --shard 2/4 --quiet 2> s2.txt &&
python3 rows.py s1.sqlite 'SELECT input_sha256 FROM runs ORDER BY 1' > s1.rows &&
python3 rows.py s2.sqlite 'SELECT input_sha256 FROM runs ORDER BY 1' > s2.rows &&
[[ -s s1.rows ]] && [[ \$(wc -l < s1.rows) -lt $logs ]] && cmp s1.rows s2.rows"

# PostgreSQL: a server of the test's own; two stations at once; the same results as SQLite.
pg=$(mktemp -d /tmp/gyrocal-pg.XXXXXX)
if url=$("$here/../support/pg_server.sh" start "$pg"); then
  check "two stations at once on PostgreSQL" bash -c "
'$gyrocal' batch --spec line.json --logs 'logs/unit-*.csv' --db '$url' --out-dir pg-units --station A --jobs 2 --quiet 2> pg-a.txt & a=\$!
'$gyrocal' batch --spec line.json --logs 'logs/unit-*.csv' --db '$url' --out-dir pg-units --station B --quiet 2> pg-b.txt & b=\$!
wait \$a && wait \$b"
  check "PostgreSQL holds each unit once, with the verdicts SQLite has" bash -c "
(cd / && psql '$url' -At -F , -c 'SELECT serial, verdict FROM runs ORDER BY serial') > pg.txt &&
python3 rows.py line.sqlite 'SELECT serial, verdict FROM runs WHERE run_id IN (SELECT min(run_id) FROM runs GROUP BY serial) ORDER BY serial' > sq.txt &&
[[ \$(wc -l < pg.txt) -eq $logs ]] && diff pg.txt sq.txt"
  check "a rerun on PostgreSQL skips every unit" "$gyrocal" batch --spec line.json --logs 'logs/unit-*.csv' --db "$url" --quiet
  check "$logs skipped" grep -q "$logs skipped as done" last-out.txt
  check "the yield page from PostgreSQL" "$gyrocal" batch report --db "$url" --out pg-yield.html
  check "says the same totals" grep -q "$logs units, $logs runs, first-pass yield $(python3 -c "print(f'{100 * $pass / $logs:.2f}')") %, $fail failing" last-out.txt
else
  check "a PostgreSQL server of the test's own" false
fi

# The yield page.
check "the yield page" "$gyrocal" batch report --db line.sqlite --out yield.html
check "its totals" grep -q "$logs units, $((logs + 1)) runs" last-out.txt
check "the page: totals, a histogram and a control chart per limit, failing units with reasons" python3 - "$fail" << 'PY'
import re, sys
fail = int(sys.argv[1])
page = open("yield.html").read()
assert page.count("<svg") == 1 + 2 * 7, page.count("<svg")
for figure in ("gyro_scale_error_percent", "gyro_bias_dps", "accel_bias_mps2"):
    assert f"{figure}: histogram" in page and f"{figure}: control chart" in page
failing = page.split('data-table="failing"')[1].split("</table>")[0]
assert failing.count("<tr>") - 1 == fail and failing.count("gyro_scale_error_percent 6.") == fail - 1 and "BAD0001" in failing
assert "default-src 'none'" in page
PY

# The other procedures: a rate table (the serial in the log's comment), a thermal chamber.
data="$here/../data/batch"
check "plan a rate-table run" "$gyrocal" plan --series R5 --max-dps 100 --hold-s 20 --out plan.json
check "simulate it" "$gyrocal" simulate --plan plan.json --device mpu6050 --out rt.csv
{ echo "# serial: RT0042"; cat rt.csv; } > rt-unit.csv
cp "$data/line-rate-table.json" "$data/line-thermal.json" .
check "a rate-table line" "$gyrocal" batch --spec line-rate-table.json --logs rt-unit.csv --db rt.sqlite --out-dir rt-units
check "passes, its serial from the header" grep -q "^RT0042: pass" last-out.txt
check_json "the rate table's limits judged on its linear fit" "$(ls rt-units/RT0042/*/unit.json)" \
  "[l['figure'] for l in d['limits']] == ['gyro_bias_dps', 'gyro_scale_error_percent', 'gyro_cross_axis_percent', 'gyro_residual_rms_dps', 'gyro_noise_density_dps_per_rthz'] and all(l['pass'] for l in d['limits'])"
check "plan a chamber ramp" "$gyrocal" plan --thermal --from-c 0 --to-c 40 --ramp-c-per-min 4 --soak-min 2 --out ramp.json
check "simulate it" "$gyrocal" simulate --plan ramp.json --device mpu6050 --sample-rate-hz 10 --out TH7-chamber.csv
check "a thermal line" "$gyrocal" batch --spec line-thermal.json --logs TH7-chamber.csv --db th.sqlite --out-dir th-units
check_json "the thermal drift judged, the thermal model written" "$(ls th-units/TH7/*/unit.json)" \
  "d['limits'][0]['figure'] == 'gyro_thermal_drift_dps' and 0.1 < d['limits'][0]['value'] < 3 and d['verdict'] == 'pass'"
check_json "a thermal model" "$(ls th-units/TH7/*/TH7-model.json)" "d['type'] == 'thermal'"

# Refusals, before anything is done.
expect_fail "an unknown key in the spec" 2 "limits[0].maximum: unknown key" "$gyrocal" batch --spec <(sed 's/"max": 5/"maximum": 5/' line.json) --logs 'logs/*.csv' --db x.sqlite
expect_fail "a figure the procedure does not give" 1 "a figure the multi-position procedure gives" "$gyrocal" batch --spec <(sed 's/gyro_bias_dps/gyro_thermal_drift_dps/' line.json) --logs 'logs/*.csv' --db x.sqlite
expect_fail "a bad shard" 2 "--shard takes i/n" "$gyrocal" batch --spec line.json --logs 'logs/*.csv' --db x.sqlite --shard 5/4
expect_fail "logs that are not there" 2 "no file matches" "$gyrocal" batch --spec line.json --logs 'nothing/*.csv' --db x.sqlite
check "no database was made by a refusal" test ! -e x.sqlite
echo "not a database" > other.sqlite
expect_fail "a file that is no database" 1 "other.sqlite" "$gyrocal" batch --spec line.json --logs 'logs/unit-U00001.csv' --db other.sqlite
check "that file is left as it was" grep -qx "not a database" other.sqlite

echo "batch_end_to_end: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
