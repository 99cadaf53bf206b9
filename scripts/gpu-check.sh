#!/usr/bin/env bash
# The GPU check, for a machine with an NVIDIA GPU, its driver, and a Python
# with PyTorch (CUDA 13 build), but no Rust toolchain and no network. Carry
# the CUDA binary and MuJoCo to it from a machine that built them:
#   make build-cuda   (writes target-cuda/mbrl-cuda, and .xz: 12 MiB of its 78)
#   carry: target-cuda/mbrl-cuda.xz, target-cuda/curand-shim, .cache/mujoco-3.17.0/lib, assets/third_party
# Then run, from the repository root: scripts/gpu-check.sh OUT_DIR
# At most about 8 minutes. It writes, under OUT_DIR:
#   nvidia-smi.txt          the GPU and driver
#   bench_learner_cuda.csv  learner steps/s, small and paper sizes, CPU (1, 2 threads) and GPU
#   fig2-cuda/, fig2-cpu/   Fig. 2's gpu_check budget (MPO, 3 seeds, 20k env steps) per device
#   returns.md              the two devices' curves side by side
#   bench_torch_*.csv       the same learner step in PyTorch on the GPU and the CPU
set -uo pipefail
OUT=${1:?usage: scripts/gpu-check.sh OUT_DIR}
mkdir -p "$OUT"
ROOT=$(cd "$(dirname "$0")/.." && pwd)
cd "$ROOT"
BIN=${MBRL_CUDA_BIN:-$ROOT/target-cuda/mbrl-cuda}
PY=${PYTHON:-python3}
if [ ! -x "$BIN" ] && [ -e "$BIN.xz" ]; then
  "$PY" -c 'import lzma, shutil, sys; shutil.copyfileobj(lzma.open(sys.argv[1]), open(sys.argv[2], "wb"))' "$BIN.xz" "$BIN" && chmod +x "$BIN"
fi
[ -x "$BIN" ] || { echo "error: $BIN is missing: build it with \`make build-cuda\` and carry it here" >&2; exit 1; }
MUJOCO_LIB=$ROOT/.cache/mujoco-3.17.0/lib
[ -e "$MUJOCO_LIB/libmujoco.so.3.17.0" ] || { echo "error: $MUJOCO_LIB/libmujoco.so.3.17.0 is missing: run \`make assets\` and carry .cache/mujoco-3.17.0" >&2; exit 1; }
# PyTorch's CUDA 13 wheels hold the runtime, cuBLAS, cuRAND and NVRTC the binary needs; the driver gives libcuda.
CU13=$("$PY" -c 'import os, nvidia; print(os.path.join(list(nvidia.__path__)[0], "cu13", "lib"))' 2>/dev/null)
[ -d "$CU13" ] || { echo "error: no nvidia/cu13/lib beside $PY's PyTorch (set PYTHON to a Python whose torch is a CUDA 13 build)" >&2; exit 1; }
export LD_LIBRARY_PATH=$CU13:$MUJOCO_LIB${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
step() { echo "== $* ($(date +%T))" | tee -a "$OUT/log.txt"; }
# Some CUDA 13 wheel sets (PyTorch 2.15's) hold no cuRAND: then the shim (scripts/curand-shim.sh).
if ldd "$BIN" | grep -q "libcurand.so.10 => not found"; then
  export LD_LIBRARY_PATH=$LD_LIBRARY_PATH:$ROOT/target-cuda/curand-shim
  echo "no libcurand.so.10 beside $CU13: using target-cuda/curand-shim" | tee -a "$OUT/log.txt"
fi
run() { timeout "$1" "${@:2}" 2>&1 | tee -a "$OUT/log.txt"; return "${PIPESTATUS[0]}"; }
status=0

step "the GPU"
nvidia-smi > "$OUT/nvidia-smi.txt" 2>&1; head -15 "$OUT/nvidia-smi.txt"
ldd "$BIN" | grep -E "cuda|cublas|curand|nvrtc|mujoco" | tee -a "$OUT/log.txt"

step "learner steps/s on the GPU and the CPU"
run 150 "$BIN" bench --device cuda --out "$OUT/bench.csv" || status=1

step "Fig. 2 gpu_check on both devices at once"
RAYON_NUM_THREADS=1 run 240 "$BIN" --results "$OUT/fig2-cuda" run experiments/fig2.yaml --budget gpu_check --device cuda --quiet &
cuda_pid=$!
RAYON_NUM_THREADS=1 run 240 "$BIN" --results "$OUT/fig2-cpu" run experiments/fig2.yaml --budget gpu_check --device cpu --quiet &
cpu_pid=$!
wait $cuda_pid || status=1
wait $cpu_pid || status=1
"$PY" - "$OUT" <<'PY' | tee "$OUT/returns.md"
import csv, glob, os, sys, statistics as st
out = sys.argv[1]
def curves(device):
    rows = {}
    for f in glob.glob(os.path.join(out, f"fig2-{device}", "**", "curves", "*.csv"), recursive=True):
        with open(f) as fh:
            for r in csv.DictReader(fh):
                if "proposal_return" in r and r.get("env_steps"):
                    rows.setdefault(int(r["env_steps"]), []).append(float(r["proposal_return"]))
    return rows
cuda, cpu = curves("cuda"), curves("cpu")
print("| env steps | cuda: policy-mean return (mean ± s.e.) | cpu | seeds |\n|---|---|---|---|")
fmt = lambda v: f"{st.mean(v):.1f} ± {st.stdev(v) / len(v) ** 0.5:.1f}" if len(v) > 1 else (f"{v[0]:.1f}" if v else "—")
for k in sorted(set(cuda) | set(cpu)):
    print(f"| {k} | {fmt(cuda.get(k, []))} | {fmt(cpu.get(k, []))} | {len(cuda.get(k, []))} / {len(cpu.get(k, []))} |")
PY

step "the same learner step in PyTorch"
for n in small paper; do
  run 60 "$BIN" learner-export --networks $n --batch 256 --out "$OUT/export-$n" --seconds 3 --device cuda \
    || { status=1; run 60 "$BIN" learner-export --networks $n --batch 256 --out "$OUT/export-$n" --seconds 3; }
done
run 120 "$PY" scripts/bench_torch.py --export "$OUT/export-small" "$OUT/export-paper" --device cuda --threads 1 --seconds 3 --out "$OUT/bench_torch_cuda.csv" || status=1
run 90 "$PY" scripts/bench_torch.py --export "$OUT/export-small" "$OUT/export-paper" --device cpu --threads 1 2 --seconds 3 --out "$OUT/bench_torch_cpu.csv" || status=1
rm -rf "$OUT"/export-*/*.safetensors
step "done (status $status)"
exit $status
