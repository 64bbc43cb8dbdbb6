#!/usr/bin/env bash
# Checks that a change of structure changed no behaviour: builds gyrocal at a base revision in a
# temporary folder, then runs the same commands with both programs and compares every file they
# write, byte for byte, and what they print, apart from lines that report a time.
#
#   tests/behaviour_unchanged.sh [BASE_REV] [PROGRAM]
#
# BASE_REV defaults to HEAD^ (the previous commit); PROGRAM to build/release/gyrocal of this work
# tree. BASE_PROGRAM=path skips the build and uses a program already built from BASE_REV.
# Compared: `gyrocal demo --out D --seed N` for seeds 1, 2 and 3 (every file and the printed
# report), `gyrocal reproduce --out D`, `gyrocal allan --json` of a simulated static log, metrics,
# compensate and plan on the first demo's files, `export` of every model type in every numeric
# form and for both flight stacks, hand-held sessions of both procedures fitted and exported
# (C headers apart from their provenance lines: the version and the model file's SHA-256), and
# the readers: every real log of ../shared (GYROCAL_SHARED=folder) converted to CSV.
# Exit 0 when everything is identical, 1 when anything differs (each difference is shown).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
base=${1:-HEAD^}
new=${2:-$here/build/release/gyrocal}
[[ -x $new ]] || { echo "behaviour_unchanged: no program at $new (build first)" >&2; exit 2; }
work=$(mktemp -d)
trap '[[ -n ${KEEP:-} ]] || rm -rf "$work"' EXIT

if [[ -n ${BASE_PROGRAM:-} ]]; then
  old=$BASE_PROGRAM  # a program already built from BASE_REV
else
  echo "behaviour_unchanged: building $(git -C "$here" rev-parse --short "$base") in $work/src" >&2
  mkdir -p "$work/src"
  git -C "$here" archive "$base" | tar -x -C "$work/src"
  cmake -S "$work/src" -B "$work/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DGYROCAL_BUILD_TESTS=OFF \
    -DGYROCAL_BUILD_BENCH=OFF >/dev/null
  cmake --build "$work/build" --target gyrocal_cli -j "$(nproc)" >/dev/null
  old=$work/build/gyrocal
fi

# Lines that report a wall time differ from run to run; everything else must not.
timeless() { grep -vE '([0-9.]+ s$|[0-9.]+ s\)|: [0-9.]+ s\b|elapsed|seconds)' "$1" || true; }

run_all() {  # run_all PROGRAM OUT: every command in OUT, with paths relative to it
  local g=$1 out=$2
  mkdir -p "$out"
  (
    cd "$out"
    for seed in 1 2 3; do
      "$g" demo --out "demo$seed" --seed "$seed" >"demo$seed.stdout" 2>"demo$seed.stderr"
    done
    # The other verbs on the first demo's files: metrics, compensate (streamed) and a threshold plan.
    "$g" metrics --means demo1/means.csv --log demo1/calibration.csv --json metrics.json >metrics.stdout 2>metrics.stderr
    "$g" compensate --model demo1/nn.json --in demo1/validation.csv --out compensated.csv >compensate.stdout 2>&1
    "$g" plan --series R10 --max-dps 200 --threshold-test --resolution-test 10 --out plan-r10.json >plan.stdout 2>&1
    "$g" reproduce --out reproduce >reproduce.stdout 2>reproduce.stderr
    "$g" simulate --static --hours 0.5 --device mpu6050 --seed 7 --out static.csv >/dev/null 2>&1
    "$g" allan --log static.csv --json allan.json >allan.stdout 2>allan.stderr
    rm static.csv  # compared through the allan results; the samples need not stay
    # export: every model type in every numeric form, and the flight stacks' files
    cp demo1/linear.json linear.json
    cp demo1/nn.json nn.json
    for type in linear-asym poly table; do "$g" fit --means demo1/means.csv --model "$type" --out "$type.json" >/dev/null 2>&1; done
    for type in linear linear-asym poly table nn; do
      for numeric in f32 f64 q31; do
        "$g" export --model "$type.json" --format c --numeric "$numeric" --lsb-per-dps 131 --out "$type-$numeric.h" \
          >"export-$type-$numeric.stdout" 2>&1
      done
      for stack in px4 ardupilot; do
        "$g" export --model "$type.json" --format "$stack" --allow-partial --out "$type.$stack" >"export-$type-$stack.stdout" 2>&1
      done
    done
    # hand-held: both procedures simulated, fitted and exported with the accelerometer part
    for procedure in ferraris multi-position; do
      "$g" plan --procedure "$procedure" --out "$procedure-plan.json" >/dev/null 2>&1
      "$g" simulate --plan "$procedure-plan.json" --device mpu6050-hand --seed 3 --out "$procedure.csv" >/dev/null 2>&1
      "$g" fit --procedure "$procedure" --log "$procedure.csv" --out "$procedure.json" >"fit-$procedure.stdout" 2>&1
      "$g" export --model "$procedure.json" --format c --numeric f32 --out "$procedure-f32.h" >/dev/null 2>&1
      "$g" export --model "$procedure.json" --format c --numeric q31 --lsb-per-dps 131 --accel-lsb-per-g 16384 \
        --out "$procedure-q31.h" >/dev/null 2>&1
      rm "$procedure.csv"
    done
    # the readers: every real log of the shared folder (when it is there; ULogs by each gyro topic)
    # converted to CSV, the demo's CSV streamed with a time window and from a pipe, and stats
    local shared=${GYROCAL_SHARED:-$here/../shared} k=0 log topic
    if [[ -d $shared/logformats ]]; then
      while IFS= read -r -d '' log; do
        for topic in "" sensor_gyro sensor_gyro_fifo sensor_combined vehicle_imu vehicle_angular_velocity; do
          [[ -z $topic || $log == *.ulg ]] || continue
          k=$((k + 1))
          "$g" convert --log "$log" ${topic:+--topic "$topic"} --out "log$k.csv" >"convert$k.stdout" 2>&1 \
            || echo "exit status $?" >>"convert$k.stdout"
        done
      done < <(find "$shared/logformats" "$shared/realdata" -type f \( -name '*.ulg' -o -name '*.BIN' -o -name '*.bag' \
        -o -name '*.db3' -o -name '*.mcap' -o -name '*.csv' \) -print0 | sort -z)
    fi
    "$g" convert --log demo1/validation.csv --start-s 10 --end-s 60 --out window.csv >window.stdout 2>&1
    "$g" convert --log /dev/stdin --out piped.csv <demo1/validation.csv >piped.stdout 2>&1
    "$g" stats --log demo1/calibration.csv >stats.stdout 2>&1
  )
}

run_all "$old" "$work/old"
run_all "$new" "$work/new"

status=0
while IFS= read -r -d '' file; do
  rel=${file#"$work/old/"}
  other=$work/new/$rel
  if [[ ! -f $other ]]; then echo "missing in the new run: $rel"; status=1; continue; fi
  if cmp -s "$file" "$other"; then continue; fi
  case $rel in
    *.h)  # the provenance lines name the program's version and the model file's hash
      if ! diff <(grep -vE '^ \* (Written by gyrocal|SHA-256 of)' "$file") <(grep -vE '^ \* (Written by gyrocal|SHA-256 of)' "$other") >/dev/null; then
        echo "differs: $rel"; diff "$file" "$other" | head -20 || true; status=1
      fi ;;
    *.stdout | *.stderr)
      if ! diff <(timeless "$file") <(timeless "$other") >/dev/null; then
        echo "differs: $rel"; diff <(timeless "$file") <(timeless "$other") | head -20 || true; status=1
      fi ;;
    *) echo "differs: $rel"; cmp "$file" "$other" | head -2 || true; status=1 ;;
  esac
done < <(find "$work/old" -type f -print0 | sort -z)
while IFS= read -r -d '' file; do
  rel=${file#"$work/new/"}
  [[ -f $work/old/$rel ]] || { echo "only in the new run: $rel"; status=1; }
done < <(find "$work/new" -type f -print0)

count=$(find "$work/old" -type f | wc -l)
if [[ $status -eq 0 ]]; then echo "behaviour_unchanged: $count files identical to $base"; fi
exit $status
