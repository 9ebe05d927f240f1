#!/usr/bin/env bash
# The prepared GPU check of the batched trainer (issue 55, docs/gpu.md). Two steps, because
# the GPU machine has no network (no crates to build with):
#
#   bash scripts/gpu_check.sh build [BIN]      # here: builds with --features wgpu, stages
#                                              # hemopinn and the batch bench in BIN (gpu_bin/)
#                                              # and BIN.tar.xz (19 MB: what a device carries)
#   tar -xJf gpu_bin.tar.xz && bash scripts/gpu_check.sh run [BIN] [OUT]   # on the GPU machine
#
# `run` prints, and writes to OUT (default $OUT, else gpu_check_out/):
#   1. the GPU (nvidia-smi) and, sampled every 200 ms all through, its peak memory;
#   2. one batched loss + gradient evaluation (one iteration) at P = 1, 8, 50 on wgpu, and at
#      P = 1, 8 on the CPU backend (flex) beside it;
#   3. the default invert on wgpu and on the CPU: per-iteration time, CO and cSBP side by side;
#   4. a 50-subject clinical study (the own cohort's first 50) batched on the GPU
#      (`validate --batch 50 --backend wgpu`): its wall time (the CPU's: 19-36 min on 2 cores),
#      and the PINN's answers against the classical method's, which run on the CPU.
# Each step has its own time limit (GPU_CHECK_STEP_S, default 240 s) so that one slow step
# leaves the others their figures. Nothing here changes the GPU's settings.
set -uo pipefail

mode="${1:-}"
bin="$(realpath -m "${2:-gpu_bin}")"
here="$(cd "$(dirname "$0")/.." && pwd)"

case "$mode" in
build)
    cd "$here" || exit 1
    export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$here/target}"
    cargo build --release --features wgpu --bin hemopinn || exit 1
    bench=$(cargo bench -p hemopinn-train --features wgpu --bench batch --no-run --message-format=json 2>/dev/null \
        | python3 -c 'import json,sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m.get("target", {}).get("name") == "batch" and m.get("executable"):
        print(m["executable"])' | tail -1)
    [ -x "$bench" ] || { echo "gpu_check: the batch bench was not built" >&2; exit 1; }
    mkdir -p "$bin"
    cp "$CARGO_TARGET_DIR/release/hemopinn" "$bin/hemopinn"
    cp "$bench" "$bin/batch"
    strip "$bin/hemopinn" "$bin/batch" 2>/dev/null || true
    tar -cJf "$bin.tar.xz" -C "$(dirname "$bin")" "$(basename "$bin")"
    ls -l "$bin" "$bin.tar.xz"
    echo "gpu_check: staged in $bin and $bin.tar.xz; on the GPU machine: tar -xJf $(basename "$bin").tar.xz && bash scripts/gpu_check.sh run $(basename "$bin")"
    ;;
run)
    out="$(realpath -m "${3:-${OUT:-gpu_check_out}}")"
    mkdir -p "$out"
    step_s="${GPU_CHECK_STEP_S:-240}"
    for b in hemopinn batch; do
        [ -x "$bin/$b" ] || { echo "gpu_check: $bin/$b is missing: run 'bash scripts/gpu_check.sh build' first" >&2; exit 1; }
    done
    export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp}"
    log="$out/gpu_check.txt"
    exec > >(tee "$log") 2>&1
    echo "== 1. the GPU"
    nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv,noheader || echo "no nvidia-smi"
    nvidia-smi --query-gpu=memory.used --format=csv,noheader,nounits -lms 200 > "$out/memory_mib.csv" 2>/dev/null &
    sampler=$!
    trap 'kill $sampler 2>/dev/null' EXIT
    echo "== 2. one batched iteration (loss + gradient of every patient), clinical mode, f32"
    timeout "$step_s" "$bin/batch" wgpu 1 8 50 || echo "step 2 (wgpu) ended with status $?"
    timeout "$step_s" "$bin/batch" flex 1 8 || echo "step 2 (flex) ended with status $?"
    echo "== 3. the default invert, wgpu and CPU"
    for backend in wgpu flex; do
        rm -rf "$out/invert_$backend"
        /usr/bin/time -f "$backend: %e s wall, %M kB peak host memory" timeout "$step_s" \
            "$bin/hemopinn" invert --backend "$backend" --precision f32 --out "$out/invert_$backend" \
            > "$out/invert_$backend.log" 2>&1
        tail -3 "$out/invert_$backend.log"
    done
    python3 - "$out" <<'PY' || true
import json, sys
out = sys.argv[1]
for b in ("wgpu", "flex"):
    try:
        s = json.load(open(f"{out}/invert_{b}/summary.json"))
    except OSError:
        print(f"{b}: no summary"); continue
    c, p = s["clinical"], s.get("pinn", {})
    it = p.get("iterations") or 0
    wall = s.get("wall_time_s") or 0.0
    print(f"{b}: CO {c['co_l_min']:.4f} L/min, cSBP {c['central']['sbp_mmhg']:.2f} mmHg, "
          f"{it} iterations in {wall:.1f} s ({1e3 * wall / max(it, 1):.1f} ms an iteration, the checks included)")
PY
    echo "== 4. 50 subjects, clinical mode, batched on the GPU"
    rm -rf "$out/cohort" "$out/study_gpu"
    timeout "$step_s" "$bin/hemopinn" cohort generate --n 50 --seed 1 --out "$out/cohort" | tail -1
    /usr/bin/time -f "study: %e s wall, %M kB peak host memory" timeout "$((2 * step_s))" \
        "$bin/hemopinn" validate --cohort "$out/cohort" --mode clinical --batch 50 --backend wgpu --out "$out/study_gpu" \
        > "$out/study_gpu.log" 2>&1
    tail -4 "$out/study_gpu.log"
    grep -E "^Wall time|PINN minus|r\(CO\)" "$out/study_gpu/VALIDATION.md" 2>/dev/null | head -8
    kill $sampler 2>/dev/null
    sort -n "$out/memory_mib.csv" 2>/dev/null | tail -1 | sed 's/^/GPU memory used, peak over the run (MiB): /'
    echo "gpu_check: figures in $out"
    ;;
*)
    echo "usage: bash scripts/gpu_check.sh build [BIN] | run [BIN] [OUT]" >&2
    exit 2
    ;;
esac
