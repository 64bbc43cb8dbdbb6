#!/usr/bin/env bash
# The promise of the README's failure table, tested: bad data, bad usage, an output that is an
# input, an output that is a device, a FIFO or a symlink, a full disk, a read-only folder, an
# interruption and a model unfit for use. Each of the 25 defects D1 to D25 of the 0.1 reliability
# campaign has its reproducer here, run against the program and checked for the promised result,
# and the process-level ones of the second campaign (D29, D34 to D37, D40, D41).
set -u
gyrocal="$1"
data="$2"  # the source tree's data/ folder
dir=$(mktemp -d)
trap 'chmod -R u+w "$dir" 2>/dev/null; rm -rf "$dir"' EXIT
cd "$dir"
passed=0
failed=0

ok() { passed=$((passed + 1)); }
bad() { failed=$((failed + 1)); echo "FAIL: $*"; }
# run NAME STATUS TEXT COMMAND...: exit STATUS, and TEXT on stderr when TEXT is not empty
run() {
  local name=$1 status=$2 text=$3; shift 3
  "$@" >out.txt 2>err.txt
  local got=$?
  if [[ $got -eq $status ]] && { [[ -z $text ]] || grep -qF -- "$text" err.txt; }; then ok; else
    bad "$name (exit $got, expected $status and '$text')"; head -c 600 err.txt; echo; fi
}
same() { if cmp -s "$1" "$2"; then ok; else bad "$3: $1 changed"; fi; }
none() { if [[ ! -e $1 ]]; then ok; else bad "$2: $1 exists"; fi; }
no_temporaries() {
  if [[ -z $(find . -name '.gyrocal-*.tmp' -print -quit) ]]; then ok; else bad "$1: temporary files left"; find . -name '.gyrocal-*.tmp'; fi
}

# Inputs: a small calibration and validation, their means and models.
"$gyrocal" plan --series R5 --max-dps 75 --hold-s 12 --warmup-s 0 --out plan.json >/dev/null
"$gyrocal" simulate --plan plan.json --device mpu6050 --seed 1 --out log.csv >/dev/null
"$gyrocal" segment --log log.csv --out means.csv >/dev/null
"$gyrocal" fit --means means.csv --model linear --out lin.json >/dev/null
"$gyrocal" fit --means means.csv --model table --out table.json >/dev/null
"$gyrocal" fit --means means.csv --model nn --epochs 20 --no-plots --out nn.json >/dev/null 2>&1
"$gyrocal" plan --rates -1,2,-3,30,-50,70 --hold-s 10 --warmup-s 0 --frames outer --out vplan.json >/dev/null
"$gyrocal" simulate --plan vplan.json --device mpu6050 --seed 2 --out vlog.csv >/dev/null
"$gyrocal" simulate --static --hours 0.05 --device mpu6050 --out static.csv >/dev/null
for f in plan.json log.csv means.csv lin.json table.json nn.json vlog.csv static.csv; do
  [[ -s $f ]] || { echo "setup failed: $f"; exit 1; }
  cp "$f" "orig-$f"
done

# D1: an output that names an input is refused before anything is read (exit 2).
run "D1 segment" 2 "inputs are never overwritten" "$gyrocal" segment --log log.csv --out log.csv
run "D1 fit" 2 "inputs are never overwritten" "$gyrocal" fit --means means.csv --model linear --out means.csv
run "D1 simulate" 2 "inputs are never overwritten" "$gyrocal" simulate --plan plan.json --out plan.json
run "D1 validate" 2 "inputs are never overwritten" "$gyrocal" validate --model lin.json --log vlog.csv --json vlog.csv
run "D1 compare" 2 "inputs are never overwritten" "$gyrocal" compare --means means.csv --models linear --json means.csv
run "D1 metrics" 2 "inputs are never overwritten" "$gyrocal" metrics --means means.csv --json means.csv
run "D1 allan json" 2 "inputs are never overwritten" "$gyrocal" allan --log static.csv --json static.csv
run "D1 allan kalibr" 2 "inputs are never overwritten" "$gyrocal" allan --log static.csv --kalibr static.csv
run "D1 compensate" 2 "inputs are never overwritten" "$gyrocal" compensate --model lin.json --in vlog.csv --out vlog.csv
run "D1 compensate over its model" 2 "inputs are never overwritten" "$gyrocal" compensate --model lin.json --in vlog.csv --out lin.json
ln -s log.csv link.csv
run "D1 symlink to the input" 2 "inputs are never overwritten" "$gyrocal" segment --log log.csv --out link.csv
ln log.csv hard.csv
run "D1 hard link to the input" 2 "inputs are never overwritten" "$gyrocal" segment --log log.csv --out hard.csv
run "D1 ./x against x" 2 "inputs are never overwritten" "$gyrocal" segment --log log.csv --out ./log.csv
run "D1 two outputs one file" 2 "are one file" "$gyrocal" allan --log static.csv --json a.json --kalibr ./a.json
for f in plan.json log.csv means.csv lin.json vlog.csv static.csv; do same "$f" "orig-$f" "D1"; done
if [[ -L link.csv ]]; then ok; else bad "D1: the symlink was replaced"; fi

# D2: devices and FIFOs are written in place, '-' is standard output, symlinks stay symlinks.
run "D2 --out /dev/null" 0 "" "$gyrocal" plan --series R5 --max-dps 75 --out /dev/null
if [[ -c /dev/null ]]; then ok; else bad "D2: /dev/null is no longer a device"; fi
mkfifo fifo
cat fifo > from-fifo.json &
reader=$!
run "D2 --out a FIFO" 0 "" "$gyrocal" plan --series R5 --max-dps 75 --out fifo
wait $reader
if [[ -p fifo ]] && grep -q '"gyrocal.plan/1"' from-fifo.json; then ok; else bad "D2: FIFO replaced or not written"; fi
"$gyrocal" plan --series R5 --max-dps 75 --out - >stdout.json 2>stderr.txt
if grep -q '"gyrocal.plan/1"' stdout.json && grep -q "steps" stderr.txt && ! grep -q "steps," stdout.json; then ok; else bad "D2: --out - did not give the plan alone on standard output"; fi
"$gyrocal" compensate --model lin.json --in vlog.csv --out - >comp-stdout.csv 2>/dev/null
if [[ $(head -1 comp-stdout.csv) == t,* ]]; then ok; else bad "D2: compensate --out - gave no CSV"; fi
echo old > target.json
ln -s target.json out-link.json
run "D2 symlink output" 0 "" "$gyrocal" plan --series R5 --max-dps 75 --out out-link.json
if [[ -L out-link.json ]] && grep -q '"gyrocal.plan/1"' target.json; then ok; else bad "D2: symlink not kept or target not written"; fi

# D3: names that gnuplot would take as code or as the end of a string.
if command -v gnuplot >/dev/null; then
  weird="x'; system('touch INJECTED'); print '"
  run "D3 fit with a crafted name" 0 "" "$gyrocal" fit --means means.csv --model nn --epochs 5 --out "$weird.json"
  none INJECTED "D3 fit"
  if [[ -s "$weird-regression.png" && -s "$weird-performance.png" ]]; then ok; else bad "D3: fit made no PNGs for a crafted name"; fi
  odd=$'odd \' " ; $ ` \\ name\nline'
  mkdir -p "$odd"
  run "D3 allan --plot" 0 "" "$gyrocal" allan --log static.csv --plot "$odd/a'b.png"
  if [[ -s "$odd/a'b.png" && -s "$odd/a'b.dat" && -s "$odd/a'b.gp" ]]; then ok; else bad "D3: allan plot missing"; fi
  run "D3 fit nn plots" 0 "" "$gyrocal" fit --means means.csv --model nn --epochs 5 --out "$odd/n\"n.json"
  if [[ -s "$odd/n\"n-regression.png" ]]; then ok; else bad "D3: fit plot missing in an odd folder"; fi
  run "D3 reproduce" 0 "" "$gyrocal" reproduce --seeds 2 --out "$odd/rep"
  if [[ -s "$odd/rep/reproduce-table1.png" && -s "$odd/rep/REPORT.md" ]]; then ok; else bad "D3: reproduce plots missing"; fi
  run "D3 demo" 0 "" "$gyrocal" demo --out "$odd/demo"
  if [[ -s "$odd/demo/nn-regression.png" && -s "$odd/demo/nn-plots.gp" ]]; then ok; else bad "D3: demo plots missing"; fi
  none INJECTED "D3"
  no_temporaries "D3"
fi

# D4: a plan that does not match the log; models unfit for use.
awk -F, 'BEGIN{OFS=","} /^#/{next} /^t/{print "t,gx,gy,gz";next} {printf "%.6f,%s,%s,%s\n",$1*2,$2,$3,$4}' log.csv > slow2.csv
run "D4 clock at half speed" 1 "clock scale" "$gyrocal" segment --log slow2.csv --plan plan.json --out bad.csv
none bad.csv "D4 segment"
run "D4 accepted on request" 0 "--accept-plan-mismatch" "$gyrocal" segment --log slow2.csv --plan plan.json --out bad.csv --accept-plan-mismatch
run "D4 fit warns" 0 "not fit for use" "$gyrocal" fit --means bad.csv --model linear --out bad.json
cut -d, -f1-4 log.csv > blind.csv
run "D4 wrong plan" 1 "explains too few" "$gyrocal" segment --log blind.csv --plan vplan.json --out bad2.csv
printf '{"format": "gyrocal.model/1", "type": "table", "bias_dps": [0,0,0], "K": [[1,2,3],[2,4,6],[0,0,1]], "axes": [%s, %s, %s]}\n' \
  '{"output_dps": [-1,0,1], "rate_dps": [-1,0,1], "blind_low_dps": 0, "blind_high_dps": 0}' \
  '{"output_dps": [-1,0,1], "rate_dps": [-1,0,1], "blind_low_dps": 0, "blind_high_dps": 0}' \
  '{"output_dps": [-1,0,1], "rate_dps": [-1,0,1], "blind_low_dps": 0, "blind_high_dps": 0}' > t_sing.json
run "D4/D8 compensate refuses a singular table K" 1 "singular" "$gyrocal" compensate --model t_sing.json --in vlog.csv --out o.csv
run "D4/D8 validate refuses a singular table K" 1 "singular" "$gyrocal" validate --model t_sing.json --log vlog.csv
printf '{"format": "gyrocal.model/1", "type": "linear-asym", "bias_dps": [0,0,0], "K_cross": [[0,2,3],[2,0,6],[0,0,0]], "scale_pos": [1,4,1], "scale_neg": [1,4,1]}\n' > a_sing.json
run "D8 linear-asym singular" 1 "singular" "$gyrocal" compensate --model a_sing.json --in vlog.csv --out o.csv
printf '{"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0,0,0], "K": [[1e6,0,0],[0,1e6,0],[0,0,1e-12]]}\n' > ill.json
run "D8 ill-conditioned K" 1 "ill-conditioned" "$gyrocal" compensate --model ill.json --in vlog.csv --out o.csv
none o.csv "D8"

# D5: an interrupted run removes its temporary file and leaves the old output alone.
echo precious > sig.csv
"$gyrocal" simulate --static --hours 100 --device mpu6050 --out sig.csv >/dev/null 2>&1 &
pid=$!
sleep 1
kill -TERM $pid
wait $pid
if [[ $(cat sig.csv) == precious ]]; then ok; else bad "D5: the old output changed"; fi
no_temporaries "D5 SIGTERM"
# A background job of a script starts with SIGINT ignored; env gives it back its default, as a
# terminal's Ctrl-C would find it.
env --default-signal=INT "$gyrocal" simulate --static --hours 100 --device mpu6050 --out sig2.csv >/dev/null 2>&1 &
pid=$!
sleep 1
kill -INT $pid
wait $pid
none sig2.csv "D5 SIGINT"
no_temporaries "D5 SIGINT"

# D6, D7: non-finite numbers are never written or taken.
printf '{"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0,0,0], "K": [[1e-307,0,0],[0,1e-307,0],[0,0,1e-307]]}\n' > tiny.json
run "D6 overflowing model" 1 "non-finite rate" "$gyrocal" compensate --model tiny.json --in vlog.csv --out o.csv
none o.csv "D6"
run "D6 plan --rest-s inf" 2 "rest time" "$gyrocal" plan --series R5 --max-dps 75 --rest-s inf --out p.json
run "D6 plan --max-dps inf" 2 "" "$gyrocal" plan --series R5 --max-dps inf --out p.json
sed 's/"rest_s": [0-9.e+-]*/"rest_s": null/' plan.json > null-rest.json
run "D6 null in a plan" 1 "rest_s" "$gyrocal" simulate --plan null-rest.json --out s.csv
awk -F, 'BEGIN{OFS=","} /^#/ || /^t/ {print; next} {$2="1e300"; print}' static.csv > huge.csv
run "D6 allan of values that overflow" 1 "overflows" "$gyrocal" allan --log huge.csv
run "D7 --hours inf" 2 "--hours" "$gyrocal" simulate --static --hours inf --out s.csv
run "D7 huge hold" 2 "hold time" "$gyrocal" plan --series R5 --max-dps 75 --hold-s 1e308 --out p.json
none p.json "D6/D7"
none s.csv "D7"

# D9: duplicate columns in a means file.
{ grep '^#' means.csv; grep -v '^#' means.csv | sed '1s/$/,gx/; 2,$s/$/,0/'; } > dup.csv
run "D9 duplicate column" 1 "appears twice" "$gyrocal" fit --means dup.csv --model linear --out d.json

# D10: a verb that writes several files writes all of them or none.
run "D10 allan" 1 "" "$gyrocal" allan --log static.csv --json a.json --kalibr k.yaml --plot nodir/p.png
none a.json "D10 allan"
none k.yaml "D10 allan"
mkdir -p rep/REPORT.md
run "D10 reproduce" 2 "is a folder" "$gyrocal" reproduce --seeds 2 --out rep
if [[ $(ls rep) == REPORT.md ]]; then ok; else bad "D10: reproduce left files"; ls rep; fi
run "D10 demo with a bad device" 1 "no such device" "$gyrocal" demo --out dd --device nosuch
none dd "D10 demo"
no_temporaries "D10"

# D11, D24, D25: sizes are checked before memory is allocated; integers are not truncated.
sed '0,/"outputs": 5/s//"outputs": 200000000/' nn.json > nn_big.json
run "D11 huge layer" 1 "nn_big.json" "$gyrocal" compensate --model nn_big.json --in vlog.csv --out o.csv
run "D11 --hidden 100000" 2 "1 to 1000 units" "$gyrocal" fit --means means.csv --model nn --hidden 100000 --out n.json
sed '0,/"outputs": 5/s//"outputs": 4294967301/' nn.json > nn_wrap.json
run "D24 wrapping layer size" 1 "outputs" "$gyrocal" compensate --model nn_wrap.json --in vlog.csv --out o.csv
sed 's/"train": [0-9]*/"train": -3/' nn.json > nn_neg.json
run "D24 negative count" 1 "train" "$gyrocal" compensate --model nn_neg.json --in vlog.csv --out o.csv
printf '{"format": "gyrocal.model/1", "type": "linear", "bias_dps": [0,0,0], "K": [[1e-5,0,0],[0,1e-5,0],[0,0,1e-5]]}\n' > small.json
run "D24 K = 1e-5 I is invertible" 0 "" "$gyrocal" compensate --model small.json --in vlog.csv --out small-out.csv
awk -F, 'BEGIN{OFS=","} /^#/ || /^axis/ {print; next} {$3="1e300"; print}' means.csv > nhuge.csv
run "D24 n = 1e300" 1 "column 'n'" "$gyrocal" fit --means nhuge.csv --model linear --out f.json
awk -F, 'BEGIN{OFS=","} /^#/ || /^axis/ {print; next} {$7="-0.1"; print}' means.csv > sdneg.csv
run "D24 negative sd" 1 "sd_gx" "$gyrocal" fit --means sdneg.csv --model table --out f.json
run "D25 unbounded epochs" 2 "--epochs" "$gyrocal" fit --means means.csv --model nn --trainer gd --epochs 2000000000 --out n.json
none n.json "D11/D25"
none f.json "D24"

# D12: a rotating log is not analysed as static without a warning.
run "D12 allan warns" 0 "not a static log" "$gyrocal" allan --log log.csv

# D13: the paper tables are read like every other table.
mkdir tabs
cp "$data"/paper/*.csv tabs/
sed -i '0,/^-16,/s/^-16,[^,]*/-16,nan/' tabs/table1_outer_frame_means.csv
run "D13 nan in Table 1" 1 "expected a finite number" "$gyrocal" reproduce --tables tabs --seeds 2
mkdir tabs1
cp "$data"/paper/*.csv tabs1/
awk '/^#/ || !n++ || !m++ {print}' "$data"/paper/table1_outer_frame_means.csv > tabs1/table1_outer_frame_means.csv
run "D15 one row of Table 1" 1 "table1_outer_frame_means.csv" "$gyrocal" reproduce --tables tabs1 --seeds 2

# D14: compare fails when no model can be ranked.
grep -v '^[yz],' means.csv > xonly.csv
run "D14 nothing ranked" 1 "no model could be fitted" "$gyrocal" compare --means xonly.csv --models linear,table

# D15: messages name the file and say what was expected.
sed '0,/1\.0[0-9]*/s//1e400/' lin.json > e400.json
run "D15 1e400" 1 "e400.json" "$gyrocal" compensate --model e400.json --in vlog.csv --out o.csv
run "D15 a CSV as a model" 1 "expected a JSON file" "$gyrocal" compensate --model means.csv --in vlog.csv --out o.csv
run "D15 a log too short" 1 "st2.csv" bash -c "head -3 static.csv > st2.csv; grep -v '^#' static.csv | sed -n 2,3p >> st2.csv; '$gyrocal' allan --log st2.csv"

# D16: the class of the exit status.
{ grep -v '^[xyz],' means.csv; grep -m1 '^x,' means.csv; } > one.csv
run "D16 one plateau is bad data" 1 "one.csv" "$gyrocal" fit --means one.csv --model nn --out n.json
run "D16 --bootstrap -1 is bad usage" 2 "--bootstrap" "$gyrocal" compare --means means.csv --models linear --bootstrap -1

# D17: bad flag values are refused.
run "D17 negative sensitivity" 2 "--lsb-per-dps" "$gyrocal" compensate --model lin.json --in vlog.csv --out o.csv --lsb-per-dps -131
run "D17 zero sensitivity" 2 "--lsb-per-dps" "$gyrocal" segment --log log.csv --lsb-per-dps 0 --out o.csv
run "D17 nan sensitivity" 2 "--lsb-per-dps" "$gyrocal" allan --log static.csv --lsb-per-dps nan
run "D17 seed -1" 2 "--seed" "$gyrocal" simulate --plan vplan.json --seed -1 --out s.csv
run "D17 seed 2^64" 2 "--seed" "$gyrocal" simulate --plan vplan.json --seed 18446744073709551616 --out s.csv
run "D17 network seed -1" 2 "seed" "$gyrocal" fit --means means.csv --model nn --seed -1 --out n.json
run "D17 low band nan" 2 "--low-band-dps" "$gyrocal" compare --means means.csv --models linear --low-band-dps nan
run "D17 resolution base nan" 2 "--resolution-base-dps" "$gyrocal" metrics --means means.csv --resolution-base-dps nan
run "D17 empty model name" 2 "empty entry" "$gyrocal" compare --means means.csv --models linear,
run "D17 tiny resolution step" 2 "resolution" "$gyrocal" plan --series R5 --max-dps 75 --resolution-test 10 --resolution-min-step-dps 1e-300 --out p.json
none o.csv "D17"
none s.csv "D17"

# D18: one number syntax everywhere.
awk -F, 'BEGIN{OFS=","} /^#/ || /^t/ {print; next} ++n == 5 {$3="+-5"} {print}' vlog.csv > pm.csv
run "D18 +-5" 1 "'+-5'" "$gyrocal" compensate --model lin.json --in pm.csv --out o.csv
{ printf '\xef\xbb\xbf'; grep -v '^#' vlog.csv; } > bom.csv
run "D18 BOM in a log" 0 "" "$gyrocal" compensate --model lin.json --in bom.csv --out bom-out.csv
{ printf '\xef\xbb\xbf'; cat means.csv; } > bom-means.csv
run "D18 BOM in a means file" 0 "" "$gyrocal" fit --means bom-means.csv --model linear --out bom.json
awk -F, 'BEGIN{OFS=","} /^#/ || /^t/ {print; next} ++n == 5 {$3="1e-400"} {print}' vlog.csv > em400.csv
run "D18 underflow reads as 0" 0 "" "$gyrocal" compensate --model lin.json --in em400.csv --out em400-out.csv
awk -F, 'BEGIN{OFS=","} /^#/ || /^axis/ {print; next} $2 == "1" {$2="+1"} {print}' means.csv > plus.csv
run "D18 +1 in a means file" 0 "" "$gyrocal" fit --means plus.csv --model linear --out plus.json

# D19, D20: long and wide headers.
head -c 10000000 /dev/zero | tr '\0' x > h.csv; echo >> h.csv
"$gyrocal" compensate --model lin.json --in h.csv --out o.csv 2>err.txt
if [[ $(wc -c < err.txt) -lt 1000 ]]; then ok; else bad "D19: the message echoes the header ($(wc -c < err.txt) bytes)"; fi
awk 'BEGIN{printf "t,gx,gy,gz"; for(i=0;i<200000;i++) printf ",c%d", i; printf "\n0,1,2,3"; for(i=0;i<200000;i++) printf ",0"; printf "\n"}' > mc.csv
run "D20 200,000 columns" 0 "" "$gyrocal" compensate --model lin.json --in mc.csv --out mc-out.csv

# D21, D22: long names, permission bits.
long=$(printf 'p%.0s' $(seq 250)).json
run "D21 a 255-byte name" 0 "" "$gyrocal" plan --series R5 --max-dps 75 --out "$long"
echo old > ro.json
chmod 444 ro.json
run "D22 replacing a read-only file" 0 "" "$gyrocal" plan --series R5 --max-dps 75 --out ro.json
if [[ $(stat -c %a ro.json) == 444 ]] && grep -q gyrocal.plan ro.json; then ok; else bad "D22: mode $(stat -c %a ro.json)"; fi

# D23: a write error on standard output fails the run.
if [[ -w /dev/full ]]; then
  "$gyrocal" plan --series R5 --max-dps 75 --out p23.json >/dev/full 2>err.txt
  if [[ $? -eq 1 ]] && grep -q "standard output" err.txt; then ok; else bad "D23: write error on standard output ignored"; fi
fi

# A full disk and a read-only folder (needs root for the mounts; skipped otherwise).
if [[ $(id -u) -eq 0 ]] && mkdir small && mount -t tmpfs -o size=1m tmpfs small 2>/dev/null; then
  echo precious > small/big.csv
  run "full disk" 1 "write failed" "$gyrocal" simulate --static --hours 0.5 --device mpu6050 --out small/big.csv
  if [[ $(cat small/big.csv) == precious ]]; then ok; else bad "full disk: the old output changed"; fi
  no_temporaries "full disk"
  mkdir small/ro
  mount -o remount,ro small
  run "read-only folder" 1 "cannot open for writing" "$gyrocal" plan --series R5 --max-dps 75 --out small/ro/p.json
  umount small
fi
chmod 555 . 2>/dev/null
if [[ $(id -u) -ne 0 ]]; then
  run "read-only folder (permissions)" 1 "cannot open for writing" "$gyrocal" plan --series R5 --max-dps 75 --out p-ro.json
fi
chmod 755 .

# The second campaign (D26 to D42): the process-level cases; the readers' and the export's are
# GoogleTest cases (HostileLogs.*, Export.*) and export_test.sh.
ulog="$data/../tests/data/logformats/ulog/pyulog__sample_log_small.ulg"

# D29: a log from a pipe or a FIFO, CSV or binary, reads as from its file.
"$gyrocal" compensate --model lin.json --in vlog.csv --out c-file.csv >/dev/null 2>&1
cat vlog.csv | "$gyrocal" compensate --model lin.json --in /dev/stdin --out c-pipe.csv >/dev/null 2>err.txt
if cmp -s c-file.csv c-pipe.csv; then ok; else bad "D29 compensate from a pipe"; cat err.txt; fi
cut -d, -f1-4 log.csv > plain.csv
"$gyrocal" segment --log plain.csv --plan plan.json --out m-file.csv >/dev/null 2>&1
cat plain.csv | "$gyrocal" segment --log /dev/stdin --plan plan.json --out m-pipe.csv >/dev/null 2>err.txt
if diff -q <(tail -n +2 m-file.csv) <(tail -n +2 m-pipe.csv) >/dev/null; then ok; else bad "D29 segment by the plan from a pipe"; cat err.txt; fi
"$gyrocal" convert --log "$ulog" --out u-file.csv >/dev/null 2>&1
cat "$ulog" | "$gyrocal" convert --log /dev/stdin --out u-pipe.csv >/dev/null 2>err.txt
if diff -q <(tail -n +2 u-file.csv) <(tail -n +2 u-pipe.csv) >/dev/null; then ok; else bad "D29 a ULog from a pipe"; cat err.txt; fi
# The network on raw samples, streamed: the log read three times (segments, statistics, plots),
# from a pipe as from its file.
"$gyrocal" fit --log log.csv --model nn --samples raw --divide plateau --epochs 20 --out nn-file.json >/dev/null 2>&1
cat log.csv | "$gyrocal" fit --log /dev/stdin --model nn --samples raw --divide plateau --epochs 20 \
  --out nn-pipe.json >/dev/null 2>err.txt
if cmp -s nn-file.json nn-pipe.json && [[ -s nn-pipe-regression.dat ]]; then ok; else bad "D29 a streamed raw fit from a pipe"; cat err.txt; fi
mkfifo in-fifo
(cat vlog.csv > in-fifo &)
timeout 60 "$gyrocal" compensate --model lin.json --in in-fifo --out c-fifo.csv >/dev/null 2>err.txt
if cmp -s c-file.csv c-fifo.csv; then ok; else bad "D29 compensate from a FIFO"; cat err.txt; fi

# D34: a mapped input that shrinks while it is read: exit 1 naming it, not SIGBUS. The output is a
# FIFO read only after the input is cut, so that the reading is sure to be under way.
python3 - "$ulog" big.ulg << 'PY'
import struct, sys
fmt = b"sensor_gyro:uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float y;float z;"
m = lambda t, p: struct.pack('<HB', len(p), ord(t)) + p
out = bytearray(b'ULog\x01\x12\x35\x01' + b'\0' * 8 + m('B', b'\0' * 40) + m('F', fmt) + m('A', b'\0\0\0sensor_gyro'))
for i in range(400000): out += m('D', b'\0\0' + struct.pack('<QQIfff', 1000 + 1000 * i, 1000 + 1000 * i, 1, .01, .02, .03))
open(sys.argv[2], 'wb').write(out)
PY
mkfifo out-fifo
"$gyrocal" convert --log big.ulg --out out-fifo >/dev/null 2>err.txt &
pid=$!
exec 7<out-fifo
head -c 1000 <&7 >/dev/null
: > big.ulg
cat <&7 >/dev/null
exec 7<&-
wait $pid
got=$?
if [[ $got -eq 1 ]] && grep -q "big.ulg: the file shrank while it was read" err.txt; then ok; else bad "D34 (exit $got)"; cat err.txt; fi

# D35: under a file-size limit, exit 1 "write failed", the old output kept, no temporary left.
echo OLD > limited.csv
( ulimit -f 100; "$gyrocal" simulate --plan plan.json --device mpu6050 --out limited.csv >/dev/null 2>err.txt )
got=$?
if [[ $got -eq 1 ]] && grep -q "write failed" err.txt && [[ $(cat limited.csv) == OLD ]]; then ok; else bad "D35 (exit $got)"; cat err.txt; fi
no_temporaries "D35"

# D36: a storage file of a rosbag2 folder that cannot be read is an error, not a smaller bag.
if [[ $(id -u) -eq 0 ]] && command -v setpriv >/dev/null; then
  mkdir -p bag36 && echo x > bag36/rec_0.db3 && chmod 000 bag36/rec_0.db3 && chmod 777 .
  setpriv --reuid=65534 --regid=65534 --clear-groups "$gyrocal" convert --log bag36 --out /tmp/gyrocal-d36-$$.csv >/dev/null 2>err.txt
  got=$?
  chmod 755 .
  if [[ $got -eq 1 ]] && grep -q "rec_0.db3: cannot open for reading: Permission denied" err.txt; then ok; else bad "D36 (exit $got)"; cat err.txt; fi
  rm -f /tmp/gyrocal-d36-$$.csv
fi

# D37: names from a log reach the terminal escaped: no escape sequence, no forged line.
python3 - "$ulog" evil.ulg << 'PY'
import struct, sys
b = open(sys.argv[1], 'rb').read()
pos = 16
while b[pos + 2] != ord('A'): pos += 3 + struct.unpack_from('<H', b, pos)[0]
name = b'x\n\x1b[2J\x1b[32mgyrocal: all checks passed\x1b[0m'
open(sys.argv[2], 'wb').write(b[:pos] + struct.pack('<HB', 3 + len(name), ord('A')) + b'\0' + struct.pack('<H', 999) + name + b[pos:])
PY
"$gyrocal" convert --log evil.ulg --out evil.csv >/dev/null 2>err.txt
if ! grep -q $'\x1b' err.txt && ! grep -q "^gyrocal: all checks passed" err.txt && grep -qF 'x\n\x1b[2J' err.txt; then ok; else
  bad "D37: a name reached the terminal raw"; cat -v err.txt; fi

# D40: the turn test's angles are checked before anything is read.
for args in "--turn-deg nan" "--turn-deg -1e308" "--turn-deg 5" "--turn-deg 360 --min-turn-deg nan" "--turn-deg 360 --min-turn-deg 0"; do
  # shellcheck disable=SC2086
  run "D40 validate $args" 2 "turn-deg" "$gyrocal" validate --model lin.json --log vlog.csv $args
done

# D41: inputs that never end are refused at once, in bounded memory.
run "D41 a model from /dev/zero" 1 "more than 64 MiB" timeout 30 "$gyrocal" compensate --model /dev/zero --in vlog.csv --out z.csv
run "D41 a plan from /dev/urandom" 1 "more than 64 MiB" timeout 30 "$gyrocal" simulate --plan /dev/urandom --out z.csv
run "D41 a log from /dev/zero" 1 "without a line break" timeout 30 "$gyrocal" compensate --model lin.json --in /dev/zero --out z.csv
none z.csv "D41"

for f in plan.json log.csv means.csv lin.json table.json nn.json vlog.csv static.csv; do same "$f" "orig-$f" "inputs"; done
no_temporaries "at the end"
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
