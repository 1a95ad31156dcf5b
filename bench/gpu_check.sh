#!/usr/bin/env bash
# GPU check for a fresh H100 machine (CUDA 13, Python 3.12 with numpy, scipy,
# matplotlib, nanobind, scikit-build-core, cmake, ninja; no package registry):
# builds mpsflow with the CUDA backend, runs the GPU tests (CPU = GPU, and the
# validation checks on the GPU) and prints the timing table of a large 3D dam
# break on the GPU with a CPU baseline on the same machine. Well under 10 minutes.
#   bash bench/gpu_check.sh [OUTDIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-${OUT:-gpu_check_out}}"; mkdir -p "$out"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv | tee "$out/gpu.txt"

# meshio and tqdm are pure Python; install them only if the machine lacks them
python3 -m pip install -q --no-build-isolation --no-deps -C cmake.define.MPSFLOW_CUDA=ON . 2>&1 | tail -3
python3 -c "import mpsflow._core as c; r = c.cuda_unavailable_reason(); print('GPU usable' if not r else r)"

python3 -m pytest -q tests/test_gpu.py tests/test_operators.py -rs 2>&1 | tee "$out/tests.txt" | tail -5

# timing: ~1.4 M particles (l0 = 0.0085 m) on the GPU, the same case on all CPU cores for 3 steps
python3 -m mpsflow.cli bench --case dambreak3d --set particles.spacing=0.0085 --backend cuda --steps 100 \
    --warmup 10 --json "$out/timing_gpu.json" | tee "$out/timing_gpu.txt"
python3 -m mpsflow.cli bench --case dambreak3d --set particles.spacing=0.0085 --backend cpu --threads 0 --steps 3 \
    --warmup 1 --json "$out/timing_cpu.json" | tee "$out/timing_cpu.txt"
