#!/usr/bin/env bash
# gyrocal report in a real browser: the demo's page, a hand-held fit's, an Allan run's and a
# thermal fit's, rendered by Chromium (headless). Each page is drawn (its screenshot holds ink,
# and every plot, shot alone, holds its series' colours), its DOM has the plots, tables and rows
# the page was written with, the browser logs no console message and attempts no request (its
# network log), and the numbers in its tables are those of the JSON outputs of the same run.
#   tests/e2e/report_test.sh GYROCAL
set -u
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
harness="$here/harness.sh"
ink="$here/../support/png_ink.py"
gyrocal="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
cd "$dir"
# shellcheck source=harness.sh
source "$harness"
browser=$(command -v chromium-headless-shell || command -v chromium || true)
if [[ -z $browser ]]; then
  echo "report_end_to_end: no Chromium (scripts/install-deps installs chromium-headless-shell)"
  exit 1
fi
chrome() { "$browser" --no-sandbox --disable-gpu --disable-dev-shm-usage --hide-scrollbars --enable-logging=stderr "$@"; }

# renders PAGE: its DOM (NAME.dom), console (NAME.err), network log (NAME.net.json), a screenshot
# (NAME.png), and each figure alone (NAME-figN.png)
render() {
  local page=$1 name=$2
  chrome --log-net-log="$dir/$name.net.json" --dump-dom "file://$dir/$page" > "$name.dom" 2> "$name.err"
  chrome --window-size=1000,2400 --screenshot="$dir/$name.png" "file://$dir/$page" > /dev/null 2>> "$name.err"
  python3 - "$page" "$name" << 'PY'
import re, sys
page, name = sys.argv[1:]
s = open(page).read()
head = s[:s.index("<body>") + 6]
for k, fig in enumerate(re.findall(r"<figure>.*?</figure>", s, re.S)):
    open(f"{name}-fig{k}.html", "w").write(head + fig + "</body></html>")
PY
  for f in "$name"-fig*.html; do
    chrome --window-size=800,560 --screenshot="$dir/${f%.html}.png" "file://$dir/$f" > /dev/null 2>> "$name.err"
  done
}
# the checks every page gets
check_page() {
  local page=$1 name=$2 min_plots=$3
  render "$page" "$name"
  check "$name: the browser logs nothing from the page" bash -c "! grep -q 'CONSOLE' $name.err"
  check "$name: no request attempted" python3 - "$name.net.json" << 'PY'
import json, sys
d = json.load(open(sys.argv[1]))
urls = {str(e["params"][k]) for e in d["events"] for k in ("url", "original_url") if k in e.get("params", {})}
bad = [u for u in urls if not u.startswith("file://")]
assert not bad, bad
PY
  check "$name: the page is drawn" python3 -c "
import subprocess, sys
ink, colour = (float(v) for v in subprocess.check_output(['python3', '$ink', '$name.png']).split()[1::2])
assert ink > 0.02, ink"
  check "$name: every plot holds its series" bash -c "
n=0; for f in $name-fig*.png; do python3 '$ink' \$f | awk '{ if (\$4 < 0.001) exit 1 }' || exit 1; n=\$((n+1)); done; [[ \$n -ge $min_plots ]]"
  check "$name: the DOM has the page's plots, tables and rows" python3 - "$page" "$name.dom" "$min_plots" << 'PY'
import sys
page, dom, least = open(sys.argv[1]).read(), open(sys.argv[2]).read(), int(sys.argv[3])
for tag in ('<svg xmlns="http://www.w3.org/2000/svg"', "<table", "<tr>", "<figure>", "<section"):
    assert page.count(tag) == dom.count(tag), f"{tag}: {page.count(tag)} written, {dom.count(tag)} in the DOM"
assert dom.count("<figure>") >= least, dom.count("<figure>")
assert "Content-Security-Policy" in dom and "default-src 'none'" in dom
PY
}
# the table data-table=ID of PAGE as {first cell: [data-value or text of the others]}
cat > table.py << 'PY'
import html.parser, sys
class T(html.parser.HTMLParser):
    def __init__(self, want):
        super().__init__(); self.want, self.on, self.rows, self.row, self.cell = want, False, [], None, None
    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table": self.on = a.get("data-table") == self.want
        if self.on and tag == "tr": self.row = []
        if self.on and tag == "td": self.cell = [a.get("data-value"), ""]
    def handle_data(self, data):
        if self.cell is not None: self.cell[1] += data
    def handle_endtag(self, tag):
        if tag == "td" and self.cell is not None: self.row.append(self.cell); self.cell = None
        if tag == "tr" and self.row: self.rows.append(self.row); self.row = None
        if tag == "table": self.on = False
def table(path, want):
    t = T(want); t.feed(open(path).read())
    return {r[0][1]: [float(v) if v is not None else text for v, text in r[1:]] for r in t.rows}
PY

# The demo's page.
check "the demo writes its report" "$gyrocal" demo --out demo
check "the demo's page is under 1 MB" test "$(stat -c %s demo/report.html)" -lt 1000000
check_page demo/report.html demo 4
check "the demo's parameters are linear.json's, to the last digit" python3 - << 'PY'
import json, sys
sys.path.insert(0, ".")
from table import table
m = json.load(open("demo/linear.json"))
t = table("demo/report.html", "parameters-0")
for i in range(3):
    assert t[f"bias_dps[{i}]"][0] == m["bias_dps"][i] and t[f"bias_dps[{i}]"][1] == m["fit"]["bias_sd_dps"][i]
    for j in range(3):
        assert t[f"K[{i}][{j}]"][0] == m["K"][i][j] and t[f"K[{i}][{j}]"][1] == m["fit"]["K_sd"][i][j]
f = table("demo/report.html", "fit-0")
assert f["condition_number"][0] == m["fit"]["condition_number"]
PY
check "the demo's ranking is compare.json's" python3 - << 'PY'
import json, sys
sys.path.insert(0, ".")
from table import table
rows = [r for r in json.load(open("demo/compare.json")) if r.get("summary")]
t = table("demo/report.html", "comparison")
assert len(t) == len(rows)
for r in rows:
    assert t[r["model"]][0] == r["parameters"] and t[r["model"]][2] == r["low_band_dps"] and t[r["model"]][5] == r["high_band_dps"]
PY
check "the demo's Table 2 is results.json's" python3 - << 'PY'
import json, sys
sys.path.insert(0, ".")
from table import table
rows = json.load(open("demo/results.json"))
t = table("demo/report.html", "validation-x")
models = list(dict.fromkeys(r["model"] for r in rows))
for r in rows:
    if r["axis"] != "x":
        continue
    cells = t[f"{r['rate_dps']:.6g}"]
    k = models.index(r["model"])
    assert cells[0] == r["raw_dps"][0] and cells[1 + 2 * k] == r["compensated_dps"][0] and cells[2 + 2 * k] == r["abs_error_dps"]
PY
check "the same inputs give the same page but its time line" bash -c "
mkdir -p a b && (cd a && SOURCE_DATE_EPOCH=0 '$gyrocal' report --model ../demo/linear.json --means ../demo/means.csv --out r.html) &&
(cd b && SOURCE_DATE_EPOCH=86400 '$gyrocal' report --model ../demo/linear.json --means ../demo/means.csv --out r.html) &&
[[ \$(diff a/r.html b/r.html | grep -c '^[<>]') -eq 2 ]] && diff a/r.html b/r.html | grep -q 'Written 1970-01-02 00:00:00 UTC'"

# A hand-held fit's page.
check "plan Ferraris" "$gyrocal" plan --procedure ferraris --out ferraris.json
check "simulate it" "$gyrocal" simulate --plan ferraris.json --device mpu6050-hand --out ferraris.csv
check "fit it with --report" "$gyrocal" fit --procedure ferraris --log ferraris.csv --out hand.json --report hand.html
check_page hand.html hand 2
check "the hand-held page has K_a and b_a with their standard errors" python3 - << 'PY'
import json, sys
sys.path.insert(0, ".")
from table import table
m = json.load(open("hand.json"))
t = table("hand.html", "parameters-0")
for i in range(3):
    assert t[f"accel.bias_mps2[{i}]"][0] == m["accel"]["bias_mps2"][i]
    assert t[f"accel.bias_mps2[{i}]"][1] == m["fit"]["accel_bias_sd_mps2"][i]
    assert t[f"bias_dps[{i}]"][1] == m["fit"]["bias_sd_dps"][i]
rests = table("hand.html", "rests")
assert len(rests) == 9, len(rests)
PY
check "the provenance has the log's SHA-256 and the command line" bash -c "
grep -q \"SHA-256 of ferraris.csv</td><td class=\\\"t\\\">\$(sha256sum ferraris.csv | cut -c1-64)\" hand.html &&
grep -q 'gyrocal fit --procedure ferraris --log ferraris.csv --out hand.json --report hand.html' hand.html"

# An Allan run's page: the IEEE 952 table is allan --json's.
check "simulate an hour at rest" "$gyrocal" simulate --static --hours 1 --device mpu6050 --sample-rate-hz 50 --out rest.csv
check "allan with --report" "$gyrocal" allan --log rest.csv --json allan.json --report allan.html
check_page allan.html allan 3
check "the noise table is allan.json's" python3 - << 'PY'
import json, sys
sys.path.insert(0, ".")
from table import table
a = json.load(open("allan.json"))
t = table("allan.html", "noise")
row = t["noise_density_dps_rthz (deg/s/sqrt(Hz))"]
assert row[:3] == [a[k]["noise_density_dps_rthz"] for k in ("gx", "gy", "gz")], row
PY

# A thermal fit's page.
check "plan a ramp" "$gyrocal" plan --thermal --from-c 0 --to-c 40 --ramp-c-per-min 4 --soak-min 2 --out ramp.json
check "simulate it" "$gyrocal" simulate --plan ramp.json --device mpu6050 --sample-rate-hz 10 --out ramp.csv
check "fit --thermal with --report" "$gyrocal" fit --thermal --log ramp.csv --out thermal.json --report thermal.html
check_page thermal.html thermal 2
check "the thermal coefficients and their standard errors" python3 - << 'PY'
import json, sys
sys.path.insert(0, ".")
from table import table
m = json.load(open("thermal.json"))["thermal"]
t = table("thermal.html", "parameters-0")
for i in range(3):
    for k, c in enumerate(m["coefficients_dps"][i]):
        assert t[f"thermal.coefficients_dps[{i}][{k}]"] == [c, m["standard_errors_dps"][i][k], "deg/s"]
PY

expect_fail "a report needs a model" 2 "--model is required" "$gyrocal" report --out x.html
expect_fail "a missing input is refused, nothing written" 1 "no-such.csv" "$gyrocal" report --model demo/linear.json --means no-such.csv --out x.html
check "no page was left" test ! -e x.html

echo "report_end_to_end: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
