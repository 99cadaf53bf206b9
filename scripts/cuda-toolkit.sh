#!/usr/bin/env bash
# Fetches nvcc, the CUDA headers and the CUDA 13.0 libraries the `cuda` build
# links against from PyPI wheels into $1 (default .cache/cuda-13.0), and writes
# a stub libcuda.so.1 there: the driver is the one library no wheel ships, and
# the link only needs its symbols. Pinned to 13.0: the GPU machines' driver 580
# speaks CUDA 13.0, rejects the PTX of newer compilers, and cudarc 0.19 refuses it.
set -euo pipefail
PROJECT=$(cd "$(dirname "$0")/.." && pwd)
ROOT=${1:-$PROJECT/.cache/cuda-13.0}
WHEELS="nvidia-cuda-nvcc==13.0.88 nvidia-nvvm==13.0.88 nvidia-cuda-crt==13.0.88
  nvidia-cuda-runtime==13.0.96 nvidia-cuda-cccl==13.0.85 nvidia-cuda-nvrtc==13.0.88
  nvidia-curand==10.4.0.35 nvidia-cublas==13.0.2.14"
if [ -x "$ROOT/bin/nvcc" ] && [ -e "$ROOT/lib/stubs/libcuda.so.1" ]; then
  echo "$ROOT"; exit 0
fi
command -v python3 >/dev/null || { echo "error: python3 with pip is needed to fetch the CUDA wheels (Debian: apt-get install python3-pip)" >&2; exit 1; }
command -v gcc >/dev/null || { echo "error: gcc is needed to build the stub libcuda (Debian: apt-get install gcc)" >&2; exit 1; }
mkdir -p "$ROOT/wheels"
# shellcheck disable=SC2086
python3 -m pip download --quiet --no-deps --only-binary=:all: -d "$ROOT/wheels" $WHEELS
python3 - "$ROOT" <<'PY'
import os, sys, zipfile, glob, stat
root = sys.argv[1]
for whl in sorted(glob.glob(os.path.join(root, "wheels", "*.whl"))):
    with zipfile.ZipFile(whl) as z:
        for info in z.infolist():
            # Every CUDA 13 wheel lays its files under nvidia/cu13/.
            prefix = "nvidia/cu13/"
            if not info.filename.startswith(prefix) or info.is_dir():
                continue
            dest = os.path.join(root, info.filename[len(prefix):])
            os.makedirs(os.path.dirname(dest), exist_ok=True)
            with z.open(info) as src, open(dest, "wb") as out:
                out.write(src.read())
            mode = info.external_attr >> 16
            if mode & 0o111 or "/bin/" in dest or dest.endswith(".so") or ".so." in dest:
                os.chmod(dest, os.stat(dest).st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
PY
# The link wants unversioned names; the wheels ship only the sonames.
cd "$ROOT/lib"
for lib in cudart nvrtc curand cublas cublasLt; do
  real=$(ls lib$lib.so.* 2>/dev/null | sort | head -1)
  [ -n "$real" ] || { echo "error: lib$lib.so.* missing from the wheels under $ROOT/lib" >&2; exit 1; }
  ln -sf "$real" "lib$lib.so"
done
# A stub driver: every cu* entry point returns CUDA_ERROR_NO_DEVICE (100),
# so a binary linked against it starts on any machine, and asking it for a
# GPU fails with a clear error instead of a crash.
mkdir -p stubs
CUDARC_SRC=$(cargo metadata --format-version 1 --features cuda --manifest-path "$PROJECT/Cargo.toml" \
  | python3 -c 'import json, sys, os; m = json.load(sys.stdin); print(next(os.path.dirname(p["manifest_path"]) for p in m["packages"] if p["name"] == "cudarc"))')
grep -rhoE '\bfn cu[A-Z][A-Za-z0-9_]*\(' "$CUDARC_SRC/src/driver/sys" \
  | sed -e 's/^fn //' -e 's/($//' | sort -u | awk '{print "int " $1 "(void) { return 100; }"}' > stubs/libcuda_stub.c
gcc -shared -fPIC -O1 -Wl,-soname,libcuda.so.1 -o stubs/libcuda.so.1 stubs/libcuda_stub.c
ln -sf libcuda.so.1 stubs/libcuda.so
"$ROOT/bin/nvcc" --version | tail -2 >&2
echo "$ROOT"
