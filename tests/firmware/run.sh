#!/usr/bin/env bash
# Every model type exported as C, built for two real instruction sets and run on QEMU:
#   Cortex-M4F (mps2-an386): f32 in hardware float, f64 in software double, q31;
#   Cortex-M0 (microbit, nRF51): f32 in software float, q31.
# Each image runs the header's self-test and a block of test inputs; firmware_check compares what
# the chip printed with the library's compensation, within each form's tolerance. Then the cost of
# every form: flash and stack bytes, and instructions executed per sample (QEMU single-stepped,
# one translation block per instruction, counted from its exec log).
#   tests/firmware/run.sh [--update] GYROCAL FIRMWARE_CHECK WORK_DIR
# Writes WORK_DIR/cost.md, the table of the README. The costs every header states are
# data/firmware_costs.csv: a measurement more than 10 % away from its row fails, and with
# --update the file is written anew from the measurements instead (when nothing else failed).
set -euo pipefail
update=0
if [[ ${1:-} == --update ]]; then
  update=1
  shift
fi
gyrocal=$1
check=$2
work=$3
here=$(cd "$(dirname "$0")" && pwd)
costs_file=$here/../../data/firmware_costs.csv
[[ -f $costs_file ]] || { echo "run.sh: no $costs_file" >&2; exit 1; }
for tool in arm-none-eabi-gcc arm-none-eabi-nm arm-none-eabi-size qemu-system-arm; do
  command -v "$tool" > /dev/null || { echo "run.sh: $tool is missing: scripts/install-deps installs it" >&2; exit 1; }
done
rm -rf "$work"
mkdir -p "$work"
cd "$work"

# The models: the paper's device (its table has a blind zone), all five types.
"$gyrocal" demo --out demo > /dev/null
cp demo/linear.json linear.json
cp demo/nn.json nn.json
for type in linear-asym poly table; do "$gyrocal" fit --means demo/means.csv --model "$type" --out "$type.json" > /dev/null; done
# A thermal model in front of the linear one, from a short simulated chamber cycle of the mpu6050.
"$gyrocal" plan --thermal --cycle --from-c 0 --to-c 40 --ramp-c-per-min 4 --soak-min 2 --warmup-s 0 --out thermal-plan.json > /dev/null
"$gyrocal" simulate --plan thermal-plan.json --device mpu6050 --sample-rate-hz 10 --out thermal-session.csv > /dev/null
"$gyrocal" fit --thermal --log thermal-session.csv --base linear.json --hysteresis lag --out thermal.json > /dev/null
# K(T) and b(T) from rate-table runs at three soaks.
"$gyrocal" plan --series R5 --max-dps 40 --hold-s 20 --temperatures 0,30,60 --soak-min 30 --out soaks.json > /dev/null
"$gyrocal" simulate --plan soaks.json --device mpu6050 --out soaks.csv > /dev/null
"$gyrocal" fit --thermal --soaks --log soaks.csv --out thermal-scale.json > /dev/null 2>&1

lsb=131  # the MPU-6050 at +-250 deg/s
inputs=64
flags_common=(-std=c99 -Wall -Wextra -Werror -pedantic -Wconversion -Wdouble-promotion -Wshadow -O2 -ffreestanding -nostdlib -fstack-usage -I"$here" -I.)
m4=(-mcpu=cortex-m4 -mthumb -mfloat-abi=hard -mfpu=fpv4-sp-d16)
m0=(-mcpu=cortex-m0 -mthumb -mfloat-abi=soft)
qemu_common=(-nographic -monitor none -serial none)

# instructions executed by an image: QEMU's exec log through a pipe, never on disk (an f64
# network's 256 samples are 13 million lines)
count() {
  timeout 300 qemu-system-arm -M "$1" "${qemu_common[@]}" -semihosting-config enable=on,target=native \
    -singlestep -d exec,nochain -D /dev/stdout -kernel "$2" 2> /dev/null | grep -c '^Trace'
}

# The bytes of the symbols of one ELF type (FUNC or OBJECT) whose names match a pattern, each
# address counted once (libgcc gives one routine several names).
symbol_bytes() {
  arm-none-eabi-readelf -sW "$1" | awk -v type="$2" -v pat="$3" \
    '$4 == type && $8 ~ pat && !seen[$2]++ { total += $3 } END { print total + 0 }'
}

# The bytes of literal pools (constants placed in the code, ".word" lines of the disassembly)
# inside the functions whose names match a pattern: the model's numbers the compiler folded in.
pool_bytes() {
  arm-none-eabi-objdump -d "$1" | awk -v pat="$2" '
    /^[0-9a-f]+ <.*>:$/ { name = $2; gsub(/[<>:]/, "", name); inside = name ~ pat; next }
    inside && /\.word/ { total += 4 }
    END { print total + 0 }'
}

failures=0
echo "| model | chip | form | code bytes | data bytes (model and constants) | libgcc helpers bytes | stack bytes at most | instructions per sample |" > cost.md
echo "| --- | --- | --- | --- | --- | --- | --- | --- |" >> cost.md
: > costs.csv  # the measurements, in the rows of data/firmware_costs.csv
run() {  # model chip numeric
  local model=$1 chip=$2 numeric=$3 name="$1-$2-$3"
  local -a arch machine_flags
  if [[ $chip == m4f ]]; then arch=("${m4[@]}"); machine=mps2-an386; else arch=("${m0[@]}"); machine=microbit; fi
  local real=()
  case $numeric in
    f32) real=(-DREAL=float) ;;
    f64) real=(-DREAL=double) ;;
    q31) real=(-DFIXED) ;;
  esac
  mkdir -p "$name"
  "$gyrocal" export --model "$model.json" --format c --numeric "$numeric" --lsb-per-dps "$lsb" \
    --out "$name/gyrocal.h" > "$name/export.txt"
  "$check" inputs "$model.json" "$numeric" "$lsb" "$inputs" "$name/inputs.h"
  local cflags=("${flags_common[@]}" "${arch[@]}" "${real[@]}" -DHEADER='"gyrocal.h"' -DINPUTS='"inputs.h"' -I"$name")
  arm-none-eabi-gcc "${cflags[@]}" "$here/main.c" "$here/startup.c" -T "$here/image.ld" -lgcc -o "$name/test.elf"
  rm -f "$name/chip.txt"
  if ! timeout 120 qemu-system-arm -M "$machine" "${qemu_common[@]}" -chardev "file,id=sh,path=$name/chip.txt" \
      -semihosting-config "enable=on,target=native,chardev=sh" -kernel "$name/test.elf"; then
    echo "FAIL $name: the image exited with an error (self-test or fault)"; sed -n 1,3p "$name/chip.txt"
    failures=$((failures + 1))
  fi
  if ! "$check" check "$model.json" "$numeric" "$lsb" "$inputs" "$name/chip.txt" | sed "s/^/$chip: /"; then
    echo "FAIL $name"
    failures=$((failures + 1))
  fi
  # The cost: images that compensate 0 and n samples and do nothing else.
  local n=256
  (cd "$name" && arm-none-eabi-gcc "${cflags[@]}" -DBENCH=0 "$here/main.c" "$here/startup.c" -T "$here/image.ld" -lgcc -o bench0.elf)
  (cd "$name" && arm-none-eabi-gcc "${cflags[@]}" -DBENCH=$n "$here/main.c" "$here/startup.c" -T "$here/image.ld" -lgcc -o bench.elf)
  local c0 c1 code data helpers stack
  c0=$(count "$machine" "$name/bench0.elf")
  c1=$(count "$machine" "$name/bench.elf")
  # code: the compensation and the kernel functions the compiler kept apart, their instructions
  # only; data: the model's and the kernel's constants, in arrays or in the code's literal pools;
  # helpers: the compiler's software float and 64-bit routines (libgcc)
  local pool
  pool=$(pool_bytes "$name/bench.elf" '^(compensate_one|gyrocal_)')
  code=$(($(symbol_bytes "$name/bench.elf" FUNC '^(compensate_one|gyrocal_)') - pool))
  data=$(($(symbol_bytes "$name/bench.elf" OBJECT '^gyrocal_') + pool))
  helpers=$(symbol_bytes "$name/bench.elf" FUNC '^__')
  # stack: the frames of compensate_one and of every kernel function, summed (an upper bound)
  stack=$(awk '$1 ~ /compensate_one|gyrocal_/ { s += $2 } END { print s + 0 }' "$name/bench.elf-main.su")
  local per_sample=$(((c1 - c0) / n))
  echo "| $model | $chip | $numeric | $code | $data | $helpers | ${stack:-?} | $per_sample |" >> cost.md
  # The cost the headers state (data/firmware_costs.csv): the measurement must be within 10 % of it.
  local label stated
  label=$([[ $chip == m4f ]] && echo Cortex-M4F || echo Cortex-M0)
  local measured=("$code" "$data" "${stack:-0}" "$per_sample")
  echo "$model,$label,$numeric,${measured[0]},${measured[1]},${measured[2]},${measured[3]}" >> costs.csv
  stated=$(awk -F, -v m="$model" -v c="$label" -v n="$numeric" '$1 == m && $2 == c && $3 == n { print $4, $5, $6, $7 }' \
    "$costs_file")
  ((update)) && return
  if [[ -z $stated ]]; then
    echo "FAIL $name: data/firmware_costs.csv has no row for $model on $label in $numeric (run.sh --update)"
    failures=$((failures + 1))
  else
    local -a s
    read -r -a s <<< "$stated"
    local k
    for k in 0 1 2 3; do
      if (((measured[k] - s[k]) * 10 > s[k] || (s[k] - measured[k]) * 10 > s[k])); then
        echo "FAIL $name: data/firmware_costs.csv states $stated (code, data, stack, instructions); measured" \
          "${measured[*]}: run tests/firmware/run.sh --update and rebuild"
        failures=$((failures + 1))
        break
      fi
    done
  fi
}

for model in linear linear-asym poly table nn; do
  for numeric in f32 f64 q31; do run "$model" m4f "$numeric"; done
  for numeric in f32 q31; do run "$model" m0 "$numeric"; done
done
# A thermal model in front of the linear one, in every form; K(T) (thermal-scale) in f32 and q31.
for numeric in f32 f64 q31; do run thermal m4f "$numeric"; done
for numeric in f32 q31; do run thermal m0 "$numeric"; done
for numeric in f32 f64 q31; do run thermal-scale m4f "$numeric"; done
for numeric in f32 q31; do run thermal-scale m0 "$numeric"; done
cat cost.md
if ((failures > 0)); then
  echo "firmware: $failures failed"
  exit 1
fi
if ((update)); then
  # the file's comment lines and header kept, the rows replaced; written beside it, then renamed
  { grep -E '^(#|model,)' "$costs_file"; cat costs.csv; } > "$costs_file.new"
  mv "$costs_file.new" "$costs_file"
  echo "firmware: wrote $(wc -l < costs.csv) rows to data/firmware_costs.csv; rebuild to put them in the headers"
fi
echo "firmware: every model type in every form matched the library on Cortex-M4F and Cortex-M0"
