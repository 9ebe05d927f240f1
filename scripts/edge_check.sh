#!/usr/bin/env bash
# The edge targets (issue 54, docs/edge.md), run by .ci/run after the test suite: one short
# invert run's frozen model evaluated on a grid of every vessel by
#   1. hemopinn-eval for x86-64 (the reference here), with and without the AVX2+FMA kernel;
#   2. hemopinn-eval for aarch64-unknown-linux-gnu under qemu-user;
#   3. hemopinn-eval for wasm32-wasip1 under Node's WASI;
#   4. the C99 kernel (`hemopinn export --format c`) compiled with cc -std=c99 -Werror, and
#      cross-compiled for a Cortex-M4 (arm-none-eabi-gcc, single-precision FPU);
# each compared with the x86-64 build (scripts/edge_parity.py), with sizes and peak memory.
# Installs what it needs (rustup targets, Debian's cross tools) when missing.
# Usage: scripts/edge_check.sh [OUT_DIR]   (CARGO_TARGET_DIR as .ci/run; the release CLI built)
set -euo pipefail
cd "$(dirname "$0")/.."
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/hemopinn-target}"
OUT="${1:-$(mktemp -d)}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
NX=17
NT=64

SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
APT=(gcc-aarch64-linux-gnu qemu-user gcc-arm-none-eabi libnewlib-arm-none-eabi)
if ! command -v aarch64-linux-gnu-gcc >/dev/null || ! command -v qemu-aarch64 >/dev/null \
  || ! command -v arm-none-eabi-gcc >/dev/null || ! [ -d /usr/lib/arm-none-eabi/newlib ]; then
  $SUDO apt-get install -y -qq "${APT[@]}" >/dev/null \
    || { $SUDO apt-get update -qq && $SUDO apt-get install -y -qq "${APT[@]}" >/dev/null; }
fi
rustup target add aarch64-unknown-linux-gnu wasm32-wasip1 >/dev/null 2>&1

# The binary for each target: the host's as the workspace builds it (nothing rebuilt after
# the test suite), the others from the runtime package alone (no burn, no training code).
cargo build --quiet --release --workspace --bin hemopinn-eval
export CARGO_TARGET_AARCH64_UNKNOWN_LINUX_GNU_LINKER=aarch64-linux-gnu-gcc
for target in aarch64-unknown-linux-gnu wasm32-wasip1; do
  # Without debug information and symbols: the sizes are what a device receives.
  CARGO_PROFILE_RELEASE_DEBUG=false CARGO_PROFILE_RELEASE_STRIP=symbols \
    cargo build --quiet --release -p hemopinn-runtime --bin hemopinn-eval --target "$target"
done
X86="$CARGO_TARGET_DIR/release/hemopinn-eval"
ARM="$CARGO_TARGET_DIR/aarch64-unknown-linux-gnu/release/hemopinn-eval"
WASM="$CARGO_TARGET_DIR/wasm32-wasip1/release/hemopinn-eval.wasm"
QEMU=(qemu-aarch64 -L /usr/aarch64-linux-gnu)

# A frozen model with the clinical summary's sites: a short validation run.
"$CARGO_TARGET_DIR/release/hemopinn" invert --mode validation --iters 20 --refine-points 0 --force --out "$OUT/run" >/dev/null
MODEL="$OUT/run/model.safetensors"

# 1-3: the grid in f64 and f32 on each target, with each kernel (HEMOPINN_RUNTIME_KERNEL:
# unset is the target's fastest, fused on x86-64 with AVX2+FMA and on ARM64, portable on
# WebAssembly, which has no fused multiply-add; `fused` there is software).
ARM_RUN=("${QEMU[@]}" "$ARM")
WASM_RUN=(node --no-warnings runtime/wasm/run.mjs "$WASM")
for p in f64 f32; do
  for kernel in "" portable fused; do
    suffix="${kernel:+_$kernel}"
    HEMOPINN_RUNTIME_KERNEL="$kernel" "$X86" "$MODEL" --grid $NX $NT $p >"$OUT/x86_64$suffix.$p.csv"
    HEMOPINN_RUNTIME_KERNEL="$kernel" "${ARM_RUN[@]}" "$MODEL" --grid $NX $NT $p >"$OUT/aarch64$suffix.$p.csv"
    HEMOPINN_RUNTIME_KERNEL="$kernel" "${WASM_RUN[@]}" "$MODEL" --grid $NX $NT $p >"$OUT/wasm32$suffix.$p.csv"
  done
done
PARITY=(python3 scripts/edge_parity.py)
# Every target's default against x86-64's default, and each kernel against x86-64's own:
# the same kernel must give the same bits; the fused against the portable kernel, the
# rounding of a fused multiply-add (f64 1e-12; f32 within 3e-6, f32's own error against f64).
for p in f64 f32; do
  tol=$([ $p = f64 ] && echo 1e-12 || echo 3e-6)
  "${PARITY[@]}" "x86-64 portable vs x86-64 fused" "$OUT/x86_64_portable.$p.csv" "$OUT/x86_64.$p.csv" $p $tol
  "${PARITY[@]}" "aarch64 vs x86-64" "$OUT/aarch64.$p.csv" "$OUT/x86_64.$p.csv" $p 0 --same-bits
  "${PARITY[@]}" "wasm32 (portable) vs x86-64 (fused)" "$OUT/wasm32.$p.csv" "$OUT/x86_64.$p.csv" $p $tol
  for kernel in portable fused; do
    for t in aarch64 wasm32; do
      "${PARITY[@]}" "$t vs x86-64, $kernel kernel" "$OUT/${t}_$kernel.$p.csv" "$OUT/x86_64_$kernel.$p.csv" $p 0 --same-bits
    done
  done
done
"${PARITY[@]}" "x86-64 f32 vs f64" "$OUT/x86_64.f32.csv" "$OUT/x86_64.f64.csv" f64 3e-6

# 4: the C kernel on the same points, against the x86-64 runtime.
"$CARGO_TARGET_DIR/release/hemopinn" export --run "$OUT/run" --format c --out "$OUT/c" >/dev/null
cp runtime/tests/c/harness.c "$OUT/c/"
CFLAGS=(-std=c99 -O2 -Wall -Wextra -pedantic -Werror)
(cd "$OUT/c" && cc "${CFLAGS[@]}" -o harness harness.c hemopinn_model.c -lm \
  && cc "${CFLAGS[@]}" -c -o x86_64.o hemopinn_model.c \
  && cc "${CFLAGS[@]}" -DHEMOPINN_NO_F64 -c -o x86_64_f32.o hemopinn_model.c)
for p in f64 f32; do
  "$OUT/c/harness" $p <"$OUT/x86_64.$p.csv" >"$OUT/c.$p.csv"
done
"${PARITY[@]}" "C kernel vs x86-64 runtime" "$OUT/c.f64.csv" "$OUT/x86_64.f64.csv" f64 1e-12
# In f32 two evaluations differ by f32's own error (libm's tanhf, cosf and sinf against the
# runtime's, unfused against fused): the C kernel is held to 3e-6 of the runtime and of f64.
"${PARITY[@]}" "C kernel vs x86-64 runtime" "$OUT/c.f32.csv" "$OUT/x86_64.f32.csv" f32 3e-6
"${PARITY[@]}" "C kernel f32 vs x86-64 runtime f64" "$OUT/c.f32.csv" "$OUT/x86_64.f64.csv" f64 3e-6
"$OUT/c/harness" summary 1000 >"$OUT/c.summary.csv"
echo "edge C kernel: summary (1000 samples): $(sed -n 2p "$OUT/c.summary.csv")"
"$OUT/c/harness" time 20 <"$OUT/x86_64.f64.csv" | tail -n +2 | while IFS=, read -r p n ns; do
  echo "edge C kernel: x86-64 -O2 $p: $ns ns per point ($n points, 20 passes; CPU time)"
done
# Cortex-M4 (ARMv7E-M, single-precision FPU): the f32 kernel alone, every double promotion an
# error; then linked with newlib's libm into an image (a minimal main: what a firmware adds).
M4=(-std=c99 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os -Wall -Wextra -pedantic -Werror)
(cd "$OUT/c" && arm-none-eabi-gcc "${M4[@]}" -Wdouble-promotion -DHEMOPINN_NO_F64 -c -o m4_f32.o hemopinn_model.c \
  && arm-none-eabi-gcc "${M4[@]}" -c -o m4.o hemopinn_model.c \
  && printf '%s\n' '#include "hemopinn_model.h"' 'volatile float sink;' \
    'int main(void) { struct hemopinn_fields_f32 f; int k;' \
    '  for (k = 0; k < 8; k++) { if (hemopinn_eval_f32(0, 0.0f, 0.1f * (float)k, &f) == HEMOPINN_OK) sink += f.q_m3_s; }' \
    '  return 0; }' >m4_main.c \
  && arm-none-eabi-gcc "${M4[@]}" -Wdouble-promotion -DHEMOPINN_NO_F64 --specs=nano.specs --specs=nosys.specs \
    -ffunction-sections -fdata-sections -Wl,--gc-sections -o m4_image.elf m4_main.c hemopinn_model.c -lm)
section() { # object, size tool, section prefix: summed bytes
  "$2" -A "$1" | awk -v s="$3" '$1 ~ "^"s {n += $2} END {print n + 0}'
}
for o in m4_f32 m4; do
  echo "edge C kernel: Cortex-M4 -Os $o.o: text $(section "$OUT/c/$o.o" arm-none-eabi-size .text) B," \
    "rodata $(section "$OUT/c/$o.o" arm-none-eabi-size .rodata) B, data $(section "$OUT/c/$o.o" arm-none-eabi-size .data) B"
done
echo "edge C kernel: Cortex-M4 image (f32 kernel + newlib libm + minimal main): $(arm-none-eabi-size "$OUT/c/m4_image.elf" | tail -1 | awk '{print "text " $1 " B, data " $2 " B, bss " $3 " B"}')"
for o in x86_64 x86_64_f32; do
  echo "edge C kernel: x86-64 -O2 $o.o: text $(section "$OUT/c/$o.o" size .text) B, rodata $(section "$OUT/c/$o.o" size .rodata) B"
done

# Sizes and peak memory (qemu's and Node's resident sets include the emulator's and the engine's).
strip -o "$OUT/x86_64.stripped" "$X86"
peak() { /usr/bin/time -f %M "$@" 2>&1 >/dev/null | tail -1; }
echo "edge sizes: hemopinn-eval x86-64 $(stat -c %s "$OUT/x86_64.stripped") B stripped," \
  "aarch64 $(stat -c %s "$ARM") B stripped, wasm32-wasip1 $(stat -c %s "$WASM") B"
echo "edge peak memory (grid ${NX}x${NT} x 8 vessels, f64): x86-64 $(peak "$X86" "$MODEL" --grid $NX $NT f64) kB," \
  "aarch64 under qemu $(peak "${QEMU[@]}" "$ARM" "$MODEL" --grid $NX $NT f64) kB," \
  "wasm32 under Node $(peak node --no-warnings runtime/wasm/run.mjs "$WASM" "$MODEL" --grid $NX $NT f64) kB"
echo "edge: all targets agree (records in $OUT)"
